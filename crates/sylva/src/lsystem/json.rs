//! The assignment's JSON grammar format (`tp3-presets.json`): an object with
//! `theta`, `alpha`, `decay`, `iters`, `str` and `dict{symbol: {default, prob, val}}`,
//! or an object of such presets by name; Sylva's optional `leaves`, `bark`
//! and `leaf` strings ([`super::Look`]) beside them.

use super::grammar::{
    check_parameter, check_probability, check_probability_sum, is_symbol, Grammar, Rule,
    StochasticSuccessor, MAX_ITERATIONS,
};
use super::look::Look;
use super::parse::{ParseError, ParseErrorKind};
use serde_json::{Map, Value};

/// Reads one preset from JSON text. When the text holds several presets by
/// name, `name` picks one (an error lists the names when it is missing).
pub fn parse_json(
    text: &str,
    source_name: &str,
    name: Option<&str>,
) -> Result<Grammar, ParseError> {
    let fail = |line: usize, column: usize, msg: String| ParseError {
        source_name: source_name.to_string(),
        line,
        column,
        kind: ParseErrorKind::Json(msg),
    };
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let root: Value =
        serde_json::from_str(text).map_err(|e| fail(e.line(), e.column(), e.to_string()))?;
    let Value::Object(obj) = root else {
        return Err(fail(0, 0, "expected a JSON object".into()));
    };
    if obj.contains_key("str") {
        return preset(&obj, source_name, name.unwrap_or(source_name));
    }
    let names: Vec<&str> = obj.keys().map(String::as_str).collect();
    let list = names.join(", ");
    let chosen = match name {
        Some(n) => n,
        None if names.len() == 1 => names[0],
        None => {
            return Err(fail(
                0,
                0,
                format!("holds several presets; pick one of: {list}"),
            ));
        }
    };
    match obj.get(chosen) {
        Some(Value::Object(p)) => preset(p, source_name, chosen),
        Some(_) => Err(fail(0, 0, format!("preset `{chosen}` is not an object"))),
        None => Err(fail(
            0,
            0,
            format!("no preset `{chosen}`; the file has: {list}"),
        )),
    }
}

/// Names of the presets in a JSON file that holds several (empty for a single preset).
pub fn preset_names(text: &str) -> Vec<String> {
    match serde_json::from_str::<Value>(text) {
        Ok(Value::Object(obj)) if !obj.contains_key("str") => obj.keys().cloned().collect(),
        _ => Vec::new(),
    }
}

fn preset(obj: &Map<String, Value>, source: &str, name: &str) -> Result<Grammar, ParseError> {
    let fail = |msg: String| ParseError {
        source_name: source.to_string(),
        line: 0,
        column: 0,
        kind: ParseErrorKind::Json(format!("preset `{name}`: {msg}")),
    };
    for key in obj.keys() {
        if !matches!(
            key.as_str(),
            "theta" | "alpha" | "decay" | "iters" | "str" | "dict"
        ) && !Look::is_key(key)
        {
            return Err(fail(format!(
                "unknown key `{}` (known: theta, alpha, decay, iters, str, dict, {})",
                super::expr::excerpt(key),
                Look::KEYS.join(", ")
            )));
        }
    }
    let mut g = Grammar {
        name: name.to_string(),
        source: source.to_string(),
        ..Grammar::default()
    };
    for (key, slot) in [
        ("theta", &mut g.theta),
        ("alpha", &mut g.alpha),
        ("decay", &mut g.decay),
    ] {
        if let Some(v) = obj.get(key) {
            let x = v
                .as_f64()
                .ok_or_else(|| fail(format!("`{key}` is not a number")))?;
            check_parameter(key, x).map_err(fail)?;
            *slot = x;
        }
    }
    for key in Look::KEYS {
        if let Some(v) = obj.get(key) {
            // The leaves' numbers may be JSON numbers or strings.
            let text = match v {
                Value::Number(n) if Look::NUMBER_KEYS.contains(&key) => n.to_string(),
                _ => v
                    .as_str()
                    .ok_or_else(|| fail(format!("`{key}` is not a string")))?
                    .to_string(),
            };
            g.look.set(key, &text).map_err(fail)?;
        }
    }
    g.iterations = match obj.get("iters") {
        None => 0,
        Some(v) => {
            let n = v
                .as_u64()
                .ok_or_else(|| fail("`iters` is not a whole number >= 0".into()))?;
            if n > MAX_ITERATIONS as u64 {
                return Err(fail(format!(
                    "iters = {n} is over the limit of {MAX_ITERATIONS}"
                )));
            }
            n as u32
        }
    };
    let axiom = obj
        .get("str")
        .and_then(Value::as_str)
        .ok_or_else(|| fail("`str` (the axiom) is missing or not a string".into()))?;
    g.axiom = symbols(axiom).map_err(|m| fail(format!("`str`: {m}")))?;
    if g.axiom.is_empty() {
        return Err(fail("the axiom `str` is empty".into()));
    }
    let dict = match obj.get("dict") {
        None => return Ok(g),
        Some(Value::Object(d)) => d,
        Some(_) => return Err(fail("`dict` is not an object".into())),
    };
    for (sym_text, entry) in dict {
        let sym = match sym_text.as_bytes() {
            [b] if is_symbol(*b) => *b,
            _ => {
                return Err(fail(format!(
                    "dict key `{}` is not one symbol",
                    super::expr::excerpt(sym_text)
                )))
            }
        };
        let at = |m: String| fail(format!("dict.{sym_text}: {m}"));
        let Value::Object(entry) = entry else {
            return Err(at("not an object".into()));
        };
        let mut rule = Rule::default();
        for key in entry.keys() {
            if !matches!(key.as_str(), "default" | "prob" | "val") {
                return Err(at(format!(
                    "unknown key `{}` (known: default, prob, val)",
                    super::expr::excerpt(key)
                )));
            }
        }
        if let Some(d) = entry.get("default") {
            let s = d
                .as_str()
                .ok_or_else(|| at("`default` is not a string".into()))?;
            rule.default = Some(symbols(s).map_err(|m| at(format!("`default`: {m}")))?);
        }
        match (entry.get("prob"), entry.get("val")) {
            (None, None) => {}
            (Some(Value::Array(p)), Some(Value::Array(v))) => {
                if p.len() != v.len() {
                    return Err(at(format!(
                        "`prob` has {} entries, `val` {}",
                        p.len(),
                        v.len()
                    )));
                }
                for (k, (p, v)) in p.iter().zip(v).enumerate() {
                    let probability = p
                        .as_f64()
                        .ok_or_else(|| at(format!("prob[{k}] is not a number")))?;
                    check_probability(probability).map_err(|m| at(format!("prob[{k}]: {m}")))?;
                    let s = v
                        .as_str()
                        .ok_or_else(|| at(format!("val[{k}] is not a string")))?;
                    let successor = symbols(s).map_err(|m| at(format!("val[{k}]: {m}")))?;
                    rule.stochastic.push(StochasticSuccessor {
                        probability,
                        successor,
                    });
                }
                check_probability_sum(&rule.stochastic).map_err(at)?;
            }
            _ => {
                return Err(at(
                    "`prob` and `val` must both be arrays, given together".into()
                ))
            }
        }
        g.rules.insert(sym, rule);
    }
    Ok(g)
}

fn symbols(s: &str) -> Result<Vec<u8>, String> {
    match s.chars().find(|&c| !c.is_ascii() || !is_symbol(c as u8)) {
        Some(c) => Err(format!("`{c}` is not a symbol")),
        None => Ok(s.as_bytes().to_vec()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TP3: &str = include_str!("../../presets/tp3-presets.json");

    #[test]
    fn reads_the_assignment_presets() {
        let names = preset_names(TP3);
        assert_eq!(names.len(), 4);
        let g = parse_json(TP3, "tp3.json", Some("SmallTree")).unwrap();
        assert_eq!(g.axiom, b"BBBBBA");
        assert_eq!(g.iterations, 8);
        assert_eq!(g.rules[&b'B'].default.as_deref(), Some(&b"\\B"[..]));
        assert_eq!(g.rules[&b'B'].stochastic[1].successor, b"\\\\B");
        let tiny = parse_json(TP3, "tp3.json", Some("TinyTree")).unwrap();
        assert!(tiny.rules.is_empty());
        assert_eq!(tiny.iterations, 0);
        assert!(parse_json(TP3, "tp3.json", None)
            .unwrap_err()
            .to_string()
            .contains("FanTree"));
    }

    #[test]
    fn json_errors_say_where() {
        let e = parse_json("{\"str\": \"A\",\n \"theta\": }", "x.json", None).unwrap_err();
        assert_eq!(e.line, 2);
        let e = parse_json(
            r#"{"str":"A","dict":{"A":{"prob":[0.5,0.4],"val":["A","B"]}}}"#,
            "x.json",
            None,
        )
        .unwrap_err();
        assert!(e.to_string().contains("dict.A"), "{e}");
        let e = parse_json(r#"{"str":"","alpha":1}"#, "x.json", None).unwrap_err();
        assert!(e.to_string().contains("empty"), "{e}");
        let e = parse_json(r#"{"str":"A","alpha":-1}"#, "x.json", None).unwrap_err();
        assert!(e.to_string().contains("negative"), "{e}");
        // A byte-order mark; the same symmetric tolerance on sums as the text format.
        assert!(parse_json("\u{feff}{\"str\": \"A\"}", "x.json", None).is_ok());
        for (p, ok) in [
            (0.499999, true),
            (0.500001, true),
            (0.4999989, false),
            (0.5000011, false),
        ] {
            let text =
                format!(r#"{{"str":"A","dict":{{"A":{{"prob":[0.5,{p}],"val":["A","B"]}}}}}}"#);
            assert_eq!(parse_json(&text, "x.json", None).is_ok(), ok, "0.5 + {p}");
        }
        let e = parse_json(
            &format!(r#"{{"str":"A","{}":1}}"#, "k".repeat(1 << 20)),
            "x.json",
            None,
        );
        assert!(e.unwrap_err().to_string().len() < 200);
    }
}
