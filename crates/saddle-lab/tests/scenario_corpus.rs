//! Tricky scenario files kept in `tests/corpus/`: each says on its first line what reading
//! it must give (`# expect: ok`, `# expect: syntax`, `# expect: error <dotted field>`, or
//! `# expect: error-any` for any field), and this test reads them all. Add a file here for
//! every parser bug found.

use std::path::Path;

use saddle_lab::scenario::{self, ErrorKind};

#[test]
fn every_corpus_file_reads_as_its_first_line_says() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/corpus");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    assert!(files.len() >= 20, "corpus too small: {}", files.len());
    for f in files {
        let text = std::fs::read_to_string(&f).unwrap();
        let expect = text
            .lines()
            .next()
            .and_then(|l| l.strip_prefix("# expect: "))
            .unwrap_or_else(|| panic!("{}: first line must be `# expect: ...`", f.display()))
            .trim()
            .to_string();
        let got = scenario::load(&f).and_then(|s| saddle_lab::sweep::expand(&s).map(|_| ()));
        let origin = f.display().to_string();
        match (expect.as_str(), got) {
            ("ok", Ok(())) => {}
            ("syntax", Err(e)) if e.kind == ErrorKind::Syntax => {
                assert!(e.reason.contains("line"), "{e}");
                assert!(e.to_string().starts_with(&origin), "{e}");
            }
            ("error-any", Err(e)) if e.kind != ErrorKind::Syntax => {
                assert!(!e.field.is_empty(), "{e}");
            }
            (exp, Err(e)) if exp.starts_with("error ") => {
                assert_eq!(e.field, exp["error ".len()..], "{}: {e}", f.display());
                assert!(e.to_string().starts_with(&origin), "{e}");
            }
            (exp, got) => panic!("{}: expected {exp}, got {got:?}", f.display()),
        }
    }
}
