//! Random mutations of valid scenario files never panic the reader, and every error names
//! the file and either a field or (for syntax errors) a line.

use proptest::prelude::*;
use saddle_lab::scenario::{self, ErrorKind};

/// Valid seeds for the mutations: the documented defaults and a sweep file.
fn seeds() -> Vec<String> {
    vec![
        scenario::DEFAULTS_TOML.to_string(),
        "schema_version = 1\n[controller]\nkind = \"hinf\"\ngamma = 3.0\nq = [1,1,1,1,1,1,1,1,1,1,1,1]\n\
         [[perturbations.faults]]\nkind = \"rotor_loss\"\nrotor = 1\nfraction = 0.5\ntime = 2.0\n\
         [sweep]\nseeds = 2\ngrid = { \"controller.gamma\" = [2.0, 5.0] }\n"
            .to_string(),
    ]
}

/// Tokens that make interesting replacements: wrong types, non-finite, edge numbers.
const TOKENS: &[&str] = &[
    "nan",
    "-inf",
    "inf",
    "0",
    "-0.0",
    "-1",
    "1e308",
    "1e-320",
    "\"\"",
    "\"x\"",
    "[]",
    "[[]]",
    "{}",
    "true",
    "=",
    "[",
    "]",
    "\"",
    "#",
    "\n",
    ".",
    "[sweep]",
    "[[a]]",
    "kind",
    "-9223372036854775808",
    "{ kind = \"circle\" }",
    "1979-05-27T07:32:00Z",
];

#[derive(Clone, Debug)]
enum Mutation {
    Delete { at: usize, len: usize },
    Insert { at: usize, token: usize },
    ReplaceValue { line: usize, token: usize },
    EditKey { line: usize, at: usize, ch: char },
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (any::<usize>(), 1usize..20).prop_map(|(at, len)| Mutation::Delete { at, len }),
        (any::<usize>(), 0..TOKENS.len()).prop_map(|(at, token)| Mutation::Insert { at, token }),
        (any::<usize>(), 0..TOKENS.len())
            .prop_map(|(line, token)| Mutation::ReplaceValue { line, token }),
        (any::<usize>(), any::<usize>(), prop::char::range('a', 'z'))
            .prop_map(|(line, at, ch)| Mutation::EditKey { line, at, ch }),
    ]
}

fn char_boundary(s: &str, at: usize) -> usize {
    let mut i = at % (s.len() + 1);
    while !s.is_char_boundary(i) {
        i -= 1;
    }
    i
}

fn apply(text: &str, m: &Mutation) -> String {
    match *m {
        Mutation::Delete { at, len } => {
            let a = char_boundary(text, at);
            let b = char_boundary(text, (a + len).min(text.len()));
            format!("{}{}", &text[..a], &text[b.max(a)..])
        }
        Mutation::Insert { at, token } => {
            let a = char_boundary(text, at);
            format!("{}{}{}", &text[..a], TOKENS[token], &text[a..])
        }
        Mutation::ReplaceValue { line, token } => {
            let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
            let i = line % lines.len();
            if let Some(eq) = lines[i].find('=') {
                lines[i] = format!("{}= {}", &lines[i][..eq], TOKENS[token]);
            }
            lines.join("\n")
        }
        Mutation::EditKey { line, at, ch } => {
            let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
            let i = line % lines.len();
            if let Some(eq) = lines[i].find('=') {
                let key = &lines[i][..eq];
                let a = char_boundary(key, at);
                lines[i] = format!("{}{}{}", &lines[i][..a], ch, &lines[i][a..]);
            }
            lines.join("\n")
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, .. ProptestConfig::default() })]

    #[test]
    fn mutated_files_never_panic_and_errors_name_a_field_or_line(
        which in 0usize..2,
        muts in prop::collection::vec(mutation(), 1..4),
    ) {
        let mut text = seeds()[which].clone();
        for m in &muts {
            text = apply(&text, m);
        }
        let result = std::panic::catch_unwind(|| {
            scenario::parse(&text, "fuzz.toml").and_then(|s| saddle_lab::sweep::expand(&s).map(|_| ()))
        });
        let result = result.map_err(|_| TestCaseError::fail(format!("panic on:\n{text}")))?;
        if let Err(e) = result {
            let msg = e.to_string();
            prop_assert!(msg.starts_with("fuzz.toml: "), "{}", msg);
            match e.kind {
                ErrorKind::Syntax => prop_assert!(e.reason.contains("line"), "{}", msg),
                _ => prop_assert!(!e.field.is_empty(), "{}\n{}", msg, text),
            }
        }
    }
}
