//! FCL reading and writing: round trips, every malformed input gives an error (never a
//! panic), errors carry their position.

mod common;

use brids_fuzzy::{FuzzyError, FuzzySystem, Term};
use common::*;
use proptest::prelude::*;
use std::path::Path;

fn shipped(name: &str) -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../configs/fis")
        .join(name);
    std::fs::read_to_string(path).unwrap()
}

fn round_trip(s: &FuzzySystem) {
    let text = s.to_fcl();
    let back = FuzzySystem::from_fcl_str(&text)
        .unwrap_or_else(|e| panic!("written FCL does not parse: {e}\n{text}"));
    assert_eq!(&back, s, "parse(write(s)) differs from s\n{text}");
    assert_eq!(back.to_fcl(), text, "write is not stable");
}

#[test]
fn shipped_files_round_trip() {
    for name in ["reward.fcl", "expertise.fcl"] {
        let s = FuzzySystem::from_fcl_str(&shipped(name)).unwrap();
        round_trip(&s);
    }
}

#[test]
fn jfuzzylogic_style_file_is_read() {
    // lower-case keywords, comments of three kinds, shape keywords, point lists,
    // singletons, IS NOT, NOT (...), OR, parentheses, WITH, several consequents
    let text = r#"
    // a comment to the end of the line
    function_block demo
    var_input  x : real; y : real; end_var
    var_output z : real; w : real; end_var
    fuzzify x
        range := (0 .. 10);
        term low := (0, 1) (5, 0);          (* the standard's point list *)
        term high := trape 4 8 10 10;
        term mid := gauss 5 1.5;
    end_fuzzify
    fuzzify y
        range := (-1 .. 1);
        term neg := sigm -6 0;   /* falling sigmoid */
        term pos := gbell 0.5 2 1;
    end_fuzzify
    defuzzify z
        term a := trian 0 1 2;
        term b := ramp 1 3;
        term c := rect 2.5 3;
        range := (0 .. 3);
        method : coa;
        default := nc;
    end_defuzzify
    defuzzify w
        range := (0 .. 1);
        term lo := 0.25;
        term hi := singleton 0.75;
        method : cogs;
        default := 0.5;
    end_defuzzify
    ruleblock first
        and : prod;
        act : prod;
        accu : bsum;
        rule 1 : if x is low and y is not neg then z is a, w is lo;
        rule 2 : if not (x is high or x is mid) then z is b with 0.5;
        rule r3 : if (x is mid) and (y is pos or y is neg) then z is c and w is hi with 0.25;
    end_ruleblock
    end_function_block
    "#;
    let s = FuzzySystem::from_fcl_str(text).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.inputs().len(), 2);
    assert_eq!(s.outputs().len(), 2);
    assert_eq!(s.rule_count(), 3);
    // `and : prod` alone brings its dual `or : asum`
    assert_eq!(s.rule_blocks()[0].or, brids_fuzzy::OrOp::ProbabilisticSum);
    assert_eq!(s.outputs()[0].default, None);
    assert_eq!(s.outputs()[1].default, Some(0.5));
    assert_eq!(
        s.inputs()[0].terms[0].term,
        Term::Points(vec![(0.0, 1.0), (5.0, 0.0)])
    );
    assert_eq!(s.outputs()[1].terms[0].term, Term::Singleton(0.25));
    assert!(!s.output_is_exact(5));
    round_trip(&s);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, ..ProptestConfig::default() })]

    #[test]
    fn random_systems_round_trip(seed in any::<u64>(), k in 0..3usize) {
        let kind = [OutputKind::PiecewiseLinear, OutputKind::Smooth, OutputKind::Singletons][k];
        round_trip(&random_system(seed, kind));
    }
}

// ------------------------------------------------------------------ malformed input

const HEAD: &str = "FUNCTION_BLOCK t\nVAR_INPUT x : REAL; END_VAR\nVAR_OUTPUT y : REAL; END_VAR\n";
const FUZZ_X: &str = "FUZZIFY x\n RANGE := (0 .. 1);\n TERM a := trian 0 0.5 1;\nEND_FUZZIFY\n";
const DEFUZZ_Y: &str =
    "DEFUZZIFY y\n RANGE := (0 .. 1);\n TERM b := trian 0 0.5 1;\nEND_DEFUZZIFY\n";
const RULES: &str = "RULEBLOCK r\n RULE 1 : IF x IS a THEN y IS b;\nEND_RULEBLOCK\n";

fn file(fx: &str, dy: &str, rules: &str) -> String {
    format!("{HEAD}{fx}{dy}{rules}END_FUNCTION_BLOCK\n")
}

#[test]
fn the_minimal_file_is_valid() {
    FuzzySystem::from_fcl_str(&file(FUZZ_X, DEFUZZ_Y, RULES)).unwrap();
}

#[test]
fn malformed_files_give_errors() {
    let fx_with =
        |term: &str| format!("FUZZIFY x\n RANGE := (0 .. 1);\n TERM a := {term};\nEND_FUZZIFY\n");
    let dy_with = |body: &str| format!("DEFUZZIFY y\n{body}\nEND_DEFUZZIFY\n");
    let rules_with = |r: &str| format!("RULEBLOCK r\n {r}\nEND_RULEBLOCK\n");
    // (text, a fragment the message must contain)
    let cases: Vec<(String, &str)> = vec![
        (String::new(), "expected `FUNCTION_BLOCK`"),
        ("FUNCTION_BLOCK t\nVAR_INPUT x : REAL; END_VAR\n".into(), "end of file"),
        (file(&fx_with("triangle2 0 1 2"), DEFUZZ_Y, RULES), "unknown term shape `triangle2`"),
        (file(&fx_with("trian 0 1"), DEFUZZ_Y, RULES), "expected a number"),
        (format!("{HEAD}(* never closed"), "comment is not closed"),
        (file(&fx_with("trian 0 1e999 2"), DEFUZZ_Y, RULES), "not a finite number"),
        (file(&fx_with("trian 0 @ 2"), DEFUZZ_Y, RULES), "unexpected character `@`"),
        (file("FUZZIFY x\n RANGE := (0 , 1);\n TERM a := trian 0 0.5 1;\nEND_FUZZIFY\n", DEFUZZ_Y, RULES), "expected `..`"),
        (file("FUZZIFY x\n RANGE := (0 .. 1);\n TERM a := trian 0 0.5 1\nEND_FUZZIFY\n", DEFUZZ_Y, RULES), "expected `;`"),
        (file(FUZZ_X, &dy_with(" RANGE := (0 .. 1);\n TERM b := trian 0 0.5 1;\n METHOD : FOO;"), RULES), "unknown METHOD `FOO`"),
        (file(FUZZ_X, DEFUZZ_Y, &rules_with("ACCU : MIN;\n RULE 1 : IF x IS a THEN y IS b;")), "unknown ACCU operator"),
        (file(FUZZ_X, DEFUZZ_Y, &rules_with("AND : MAX;\n RULE 1 : IF x IS a THEN y IS b;")), "unknown AND operator"),
        (file("FUZZIFY x\n RANGE := (1 .. -1);\n TERM a := trian 0 0.5 1;\nEND_FUZZIFY\n", DEFUZZ_Y, RULES), "empty or inverted"),
        (file(&fx_with("trian 1 0.5 0"), DEFUZZ_Y, RULES), "triangle needs a <= b <= c"),
        (file(&fx_with("trape 0 0.5 0.2 1"), DEFUZZ_Y, RULES), "trapezoid needs"),
        (file(&fx_with("gauss 0.5 0"), DEFUZZ_Y, RULES), "sigma > 0"),
        (file(&fx_with("gbell 0 1 0.5"), DEFUZZ_Y, RULES), "bell needs a > 0"),
        (file(&fx_with("sigm 0 0.5"), DEFUZZ_Y, RULES), "slope != 0"),
        (file(&fx_with("ramp 0.5 0.5"), DEFUZZ_Y, RULES), "ramp needs start != end"),
        (file(&fx_with("rect 0.5 0.2"), DEFUZZ_Y, RULES), "rectangle needs start < end"),
        (file(&fx_with("(0.5, 1) (0.2, 0)"), DEFUZZ_Y, RULES), "below the previous point"),
        (file(&fx_with("(0.5, 1.5) (0.7, 0)"), DEFUZZ_Y, RULES), "outside [0, 1]"),
        (file(&fx_with("(0.5, 1)"), DEFUZZ_Y, RULES), "at least 2 points"),
        (file(&fx_with("(0.5, 0) (0.5, 1) (0.5, 0)"), DEFUZZ_Y, RULES), "more than two points"),
        (file(&fx_with("trian 2 3 4"), DEFUZZ_Y, RULES), "lies outside its universe"),
        (file(FUZZ_X, &dy_with(" RANGE := (0 .. 1);\n TERM b := trian 2 3 4;"), RULES), "no area inside its universe"),
        (file(FUZZ_X, DEFUZZ_Y, &rules_with("RULE 1 : IF z IS a THEN y IS b;")), "unknown input variable `z`"),
        (file(FUZZ_X, DEFUZZ_Y, &rules_with("RULE 1 : IF x IS q THEN y IS b;")), "input `x` has no term `q`"),
        (file(FUZZ_X, DEFUZZ_Y, &rules_with("RULE 1 : IF x IS a THEN y IS q;")), "output `y` has no term `q`"),
        (file(FUZZ_X, DEFUZZ_Y, &rules_with("RULE 1 : IF y IS b THEN y IS b;")), "uses output `y` in its condition"),
        (file(FUZZ_X, DEFUZZ_Y, &rules_with("RULE 1 : IF x IS a THEN x IS a;")), "which is an input"),
        (file(FUZZ_X, DEFUZZ_Y, &rules_with("RULE 1 : IF x IS a THEN y IS b WITH 1.5;")), "weight 1.5 is not in [0, 1]"),
        (file(FUZZ_X, DEFUZZ_Y, &rules_with("RULE 1 : IF x IS a THEN y IS b;\n RULE 1 : IF x IS a THEN y IS b;")), "declared more than once"),
        (file(FUZZ_X, DEFUZZ_Y, &rules_with("")), "no rules"),
        (file(FUZZ_X, DEFUZZ_Y, &rules_with("RULE 1 : IF x IS a y IS b;")), "expected `THEN`"),
        (file(FUZZ_X, DEFUZZ_Y, &rules_with("RULE 1 : x IS a THEN y IS b;")), "expected `IF`"),
        (file(FUZZ_X, DEFUZZ_Y, &rules_with("RULE 1 : IF (x IS a THEN y IS b;")), "expected `)`"),
        (file(FUZZ_X, DEFUZZ_Y, &rules_with(&format!("RULE 1 : IF {}x IS a{} THEN y IS b;", "(".repeat(5000), ")".repeat(5000)))), "nested deeper"),
        (file(FUZZ_X, DEFUZZ_Y, &rules_with(&format!("RULE 1 : IF {}x IS a THEN y IS b;", "NOT ".repeat(5000)))), "nested deeper"),
        (file("FUZZIFY x\n TERM a := trian 0 0.5 1;\nEND_FUZZIFY\n", DEFUZZ_Y, RULES), "FUZZIFY `x` has no RANGE"),
        (file("FUZZIFY x\n RANGE := (0 .. 1);\n TERM a := trian 0 0.5 1;\n TERM a := trian 0 0.5 1;\nEND_FUZZIFY\n", DEFUZZ_Y, RULES), "defined more than once"),
        (file("", DEFUZZ_Y, RULES), "input `x` has no FUZZIFY block"),
        (file(&format!("{FUZZ_X}{FUZZ_X}"), DEFUZZ_Y, RULES), "more than one FUZZIFY"),
        (file(&format!("{FUZZ_X}FUZZIFY q\n RANGE := (0 .. 1);\n TERM a := trian 0 0.5 1;\nEND_FUZZIFY\n"), DEFUZZ_Y, RULES), "names no variable declared"),
        (file(&format!("{FUZZ_X}FUZZIFY y\n RANGE := (0 .. 1);\n TERM a := trian 0 0.5 1;\nEND_FUZZIFY\n"), DEFUZZ_Y, RULES), "names an output"),
        (file(FUZZ_X, "", RULES), "output `y` has no DEFUZZIFY block"),
        (file(FUZZ_X, &dy_with(" RANGE := (0 .. 1);\n TERM b := trian 0 0.5 1;\n TERM s := 0.5;"), RULES), "mixes singleton"),
        (file(FUZZ_X, &dy_with(" RANGE := (0 .. 1);\n TERM b := trian 0 0.5 1;\n METHOD : COGS;"), RULES), "COGS"),
        (file(FUZZ_X, &dy_with(" RANGE := (0 .. 1);\n RANGE := (0 .. 2);\n TERM b := trian 0 0.5 1;"), RULES), "more than one RANGE"),
        (format!("{}garbage", file(FUZZ_X, DEFUZZ_Y, RULES)), "after END_FUNCTION_BLOCK"),
        ("FUNCTION_BLOCK t\nVAR_INPUT IF : REAL; END_VAR\n".into(), "expected a variable name"),
        ("FUNCTION_BLOCK t\nVAR_INPUT x : INT; END_VAR\n".into(), "expected `REAL`"),
        (format!("{HEAD}\u{0}"), "unexpected character"),
        (format!("{HEAD}FUZZIFY x\n RANGE := (0 .. 1);\n TERM é := trian 0 0.5 1;"), "unexpected character `é`"),
        ("FUNCTION_BLOCK t\nVAR_INPUT x : REAL; x : REAL; END_VAR\nVAR_OUTPUT y : REAL; END_VAR\n".to_string()
            + FUZZ_X + DEFUZZ_Y + RULES + "END_FUNCTION_BLOCK", "declared more than once"),
    ];
    for (text, want) in &cases {
        match FuzzySystem::from_fcl_str(text) {
            Ok(_) => panic!("accepted a malformed file (expected `{want}`):\n{text}"),
            Err(e) => {
                let msg = e.to_string();
                assert!(
                    msg.contains(want),
                    "error `{msg}` lacks `{want}` for:\n{text}"
                );
            }
        }
    }
}

#[test]
fn parse_errors_carry_line_and_column() {
    let text = "FUNCTION_BLOCK t\nVAR_INPUT\n    x : REAL\nEND_VAR\n";
    match FuzzySystem::from_fcl_str(text) {
        // `END_VAR` on line 4, column 1 where `;` was expected after `REAL`
        Err(FuzzyError::Parse {
            line,
            column,
            message,
            ..
        }) => {
            assert_eq!((line, column), (4, 1), "{message}");
            assert!(message.contains("expected `;`"));
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn validation_reports_every_problem_with_its_line() {
    let text = "FUNCTION_BLOCK t
VAR_INPUT x : REAL; END_VAR
VAR_OUTPUT y : REAL; END_VAR
FUZZIFY x
    RANGE := (0 .. 1);
    TERM a := trian 0.8 0.5 1;
END_FUZZIFY
DEFUZZIFY y
    RANGE := (0 .. 1);
    TERM b := trian 0 0.5 1;
END_DEFUZZIFY
RULEBLOCK r
    RULE 1 : IF x IS q THEN y IS b;
    RULE 2 : IF x IS a THEN y IS z WITH 2;
END_RULEBLOCK
END_FUNCTION_BLOCK
";
    match FuzzySystem::from_fcl_str(text) {
        Err(FuzzyError::Invalid { problems, .. }) => {
            let lines: Vec<usize> = problems.iter().map(|p| p.location.unwrap().line).collect();
            let text: Vec<String> = problems.iter().map(|p| p.to_string()).collect();
            assert_eq!(problems.len(), 4, "{text:#?}");
            assert_eq!(lines, vec![6, 13, 14, 14], "{text:#?}");
            assert!(text[0].contains("triangle needs"));
            assert!(text[1].contains("no term `q`"));
            assert!(text[2..].iter().any(|t| t.contains("weight 2")));
            assert!(text[2..].iter().any(|t| t.contains("no term `z`")));
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn file_errors_name_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.fcl");
    std::fs::write(&path, "FUNCTION_BLOCK\nVAR_INPUT x REAL; END_VAR").unwrap();
    let msg = FuzzySystem::from_fcl_file(&path).unwrap_err().to_string();
    assert!(
        msg.starts_with(&format!("{}:2:13:", path.display())),
        "{msg}"
    );
    let missing = dir.path().join("missing.fcl");
    let msg = FuzzySystem::from_fcl_file(&missing)
        .unwrap_err()
        .to_string();
    assert!(msg.contains("missing.fcl"), "{msg}");
}

fn mutate(base: &[u8], ops: &[(u8, usize, u8)]) -> Vec<u8> {
    let mut v = base.to_vec();
    for &(op, pos, byte) in ops {
        if v.is_empty() {
            v.push(byte);
            continue;
        }
        let p = pos % v.len();
        match op % 5 {
            0 => {
                v.remove(p);
            }
            1 => v.insert(p, byte),
            2 => v[p] = byte,
            3 => {
                let end = (p + usize::from(byte)).min(v.len());
                v.drain(p..end);
            }
            _ => {
                let end = (p + usize::from(byte % 40)).min(v.len());
                let chunk = v[p..end].to_vec();
                let q = (pos / 7) % v.len();
                v.splice(q..q, chunk);
            }
        }
    }
    v
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    #[test]
    fn mutated_files_never_panic(k in 0..2usize, ops in proptest::collection::vec((any::<u8>(), any::<usize>(), any::<u8>()), 1..6)) {
        let base = shipped(["reward.fcl", "expertise.fcl"][k]);
        let bytes = mutate(base.as_bytes(), &ops);
        let text = String::from_utf8_lossy(&bytes);
        // either outcome is fine; a panic fails the test
        if let Ok(s) = FuzzySystem::from_fcl_str(&text) {
            // whatever was accepted also writes and evaluates
            let again = FuzzySystem::from_fcl_str(&s.to_fcl()).unwrap();
            prop_assert_eq!(&again, &s);
            let mut e = brids_fuzzy::Evaluator::new(s);
            let n = e.system().inputs().len();
            let _ = e.evaluate(&vec![0.25; n]).unwrap();
        }
    }

    #[test]
    fn token_soup_never_panics(words in proptest::collection::vec(0..40usize, 0..80)) {
        const W: [&str; 40] = ["FUNCTION_BLOCK", "END_FUNCTION_BLOCK", "VAR_INPUT", "VAR_OUTPUT",
            "END_VAR", "FUZZIFY", "END_FUZZIFY", "DEFUZZIFY", "END_DEFUZZIFY", "RULEBLOCK",
            "END_RULEBLOCK", "TERM", "RANGE", "METHOD", "DEFAULT", "ACT", "ACCU", "AND", "OR",
            "NOT", "IF", "THEN", "IS", "WITH", "RULE", "REAL", "x", "y", "a", ":=", ":", ";",
            "(", ")", ",", "..", "1", "-0.5", "trian", "COG"];
        let text: Vec<&str> = words.iter().map(|&i| W[i]).collect();
        let _ = FuzzySystem::from_fcl_str(&text.join(" "));
    }
}

#[test]
fn duplicates_among_many_rules_and_terms_are_all_reported_in_source_order() {
    // 30 000 rules, three names reused (rule 7 again as the 20 000th line, rule 29 999
    // again as the last), and a term defined twice; the problems come in line order.
    // The checks look names up in sets, so a file this size is checked in milliseconds
    // (the bench `check/check_rules_100k` measures it).
    let n = 30_000;
    let mut rules = String::from("RULEBLOCK r\n");
    for k in 1..=n {
        let name = match k {
            20_000 => 7,
            30_000 => 29_999,
            _ => k,
        };
        rules.push_str(&format!(" RULE {name} : IF x IS a THEN y IS b;\n"));
    }
    rules.push_str("END_RULEBLOCK\n");
    let fx = "FUZZIFY x\n RANGE := (0 .. 1);\n TERM a := trian 0 0.5 1;\n TERM a := trian 0 0.5 1;\nEND_FUZZIFY\n";
    let text = file(fx, DEFUZZ_Y, &rules);
    let Err(FuzzyError::Invalid { problems, .. }) = FuzzySystem::from_fcl_str(&text) else {
        panic!("accepted duplicates");
    };
    let got: Vec<String> = problems.iter().map(|p| p.to_string()).collect();
    // HEAD is 3 lines and FUZZ_X's term lines are 6 and 7; DEFUZZ_Y takes 4 lines
    // (9–12) and RULEBLOCK line 13, so rule k is on line 13 + k.
    assert_eq!(
        got,
        [
            "7:2: term `a` of `x` is defined more than once".to_string(),
            format!(
                "{}:2: rule `7` of block `r` is declared more than once",
                13 + 20_000
            ),
            format!(
                "{}:2: rule `29999` of block `r` is declared more than once",
                13 + 30_000
            ),
        ]
    );
}
