//! `saddle`: the command line, a thin layer over `saddle-lab`.
fn main() {
    println!("saddle");
}
