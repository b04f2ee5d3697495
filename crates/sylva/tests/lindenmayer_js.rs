//! The parametric and context-sensitive rewriter against lindenmayer.js (the
//! npm package `lindenmayer`) under Node: each grammar is written once in
//! Sylva's `turtle: abop` text here and once as JavaScript functions in
//! tests/js/lindenmayer.mjs; the strings must agree module for module,
//! parameters to 1e-12. Needs Node and `npm ci --prefix tests/js`.
//!
//! Where the two disagree by design: lindenmayer.js lets a right context run
//! past the `]` that closes the module's branch; ABOP (section 1.8) ends the
//! search there, and Sylva follows the book (`a_right_context_ends_with_its_branch`).

use std::path::{Path, PathBuf};
use std::process::Command;
use sylva::lsystem::{derive, parse, Mode, RewriteOptions, Text};

fn js_dir() -> PathBuf {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/js");
    assert!(
        dir.join("node_modules/lindenmayer").is_dir(),
        "tests/js/node_modules/lindenmayer is missing: run `npm ci --prefix tests/js` (needs Node.js and npm)"
    );
    dir
}

fn lindenmayer(name: &str, n: u32) -> String {
    let dir = js_dir();
    let out = Command::new("node")
        .arg(dir.join("lindenmayer.mjs"))
        .arg(name)
        .arg(n.to_string())
        .current_dir(&dir)
        .output()
        .unwrap_or_else(|e| panic!("cannot run `node` ({e}): install Node.js"));
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap().trim().to_string()
}

fn sylva(text: &str, n: u32) -> String {
    let g = parse(text, "t.lsys").unwrap();
    let d = derive(&g, &RewriteOptions::new(n, Mode::Deterministic)).unwrap();
    Text {
        symbols: &d.symbols,
        params: d.params.as_ref().unwrap(),
    }
    .to_string()
}

/// Modules of a printed string: symbol and parameters.
fn modules(s: &str) -> Vec<(char, Vec<f64>)> {
    let mut out = Vec::new();
    let mut chars = s.chars().peekable();
    while let Some(c) = chars.next() {
        let mut params = Vec::new();
        if chars.peek() == Some(&'(') {
            chars.next();
            let inner: String = chars.by_ref().take_while(|&c| c != ')').collect();
            params = inner.split(',').map(|x| x.parse().unwrap()).collect();
        }
        out.push((c, params));
    }
    out
}

fn agree(name: &str, text: &str, iterations: &[u32]) {
    for &n in iterations {
        let (a, b) = (sylva(text, n), lindenmayer(name, n));
        let (ma, mb) = (modules(&a), modules(&b));
        assert_eq!(ma.len(), mb.len(), "{name}, {n} iterations:\n{a}\n{b}");
        for (k, (x, y)) in ma.iter().zip(&mb).enumerate() {
            assert_eq!(x.0, y.0, "{name}, {n} iterations, module {k}");
            assert_eq!(x.1.len(), y.1.len(), "{name}, module {k}");
            for (u, v) in x.1.iter().zip(&y.1) {
                assert!(
                    (u - v).abs() <= 1e-12 * u.abs().max(1.0),
                    "{name}, module {k}: {u} vs {v}"
                );
            }
        }
    }
}

#[test]
fn honda_agrees() {
    let text = sylva::preset::text("honda-2.6a").unwrap();
    agree("honda", text, &[0, 1, 3, 8]);
}

#[test]
fn conditions_agree() {
    let text = "turtle: abop
axiom: B(2)A(4,4)
A(x,y) : y <= 3 -> A(x*2, x+y)
A(x,y) : y > 3 -> B(x)A(x/y, 0)
B(x) : x < 1 -> C
B(x) : x >= 1 -> B(x-1)
";
    agree("conditions", text, &[1, 2, 5, 9]);
}

#[test]
fn left_context_in_branches_agrees() {
    let text = "turtle: abop
ignore: + -
axiom: B(1)A(1)[+A(2)A(3)][-A(4)[+A(5)]A(6)]A(7)A(8)
B(x) < A(y) -> B(y + 1)
B(x) -> A(x * 2)
";
    agree("signal", text, &[1, 2, 3, 6]);
}

#[test]
fn right_context_that_skips_branches_agrees() {
    let text = "turtle: abop
ignore: + -
axiom: X(0)Y(0)[+X(0)Y(0)]X(0)[-Y(0)]Y(0)
X(t) > Y(s) -> X(t + 1)Y(0)
Y(s) -> Y(s + 1)
";
    agree("right", text, &[1, 2, 4]);
}

#[test]
fn a_right_context_ends_with_its_branch() {
    // ABOP wins: A ends its branch, so B is not its right context; lindenmayer.js
    // runs past the `]` and rewrites it.
    let text = "turtle: abop\nignore: + -\naxiom: [A(1)]B(0)\nA(x) > B(y) -> Z(x)\n";
    assert_eq!(sylva(text, 1), "[A(1)]B(0)");
    assert_eq!(lindenmayer("past", 1), "[Z(1)]B(0)");
}
