//! The shipped experiment files, mutated at random (a key dropped, a value of the wrong
//! type, a number out of range or not finite, a table given twice): checking one never
//! panics, and a refusal names the file and the key or line.

use std::path::Path;

use dem_exp::experiment::Prepared;
use dem_exp::store::Shard;
use proptest::prelude::*;
use toml::{Table, Value};

/// The dotted paths of every value of a table (array items by index).
fn leaves(value: &Value, key: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
    match value {
        Value::Table(t) => {
            for (k, v) in t {
                key.push(k.clone());
                leaves(v, key, out);
                key.pop();
            }
        }
        Value::Array(items) if items.iter().any(|i| i.is_table()) => {
            for (k, v) in items.iter().enumerate() {
                key.push(k.to_string());
                leaves(v, key, out);
                key.pop();
            }
        }
        _ => out.push(key.clone()),
    }
}

fn at<'a>(value: &'a mut Value, key: &[String]) -> &'a mut Value {
    key.iter().fold(value, |v, k| match v {
        Value::Table(t) => t.get_mut(k).expect("a key of the file"),
        Value::Array(items) => &mut items[k.parse::<usize>().expect("an index")],
        _ => unreachable!("leaves walks tables and arrays only"),
    })
}

#[derive(Clone, Debug)]
enum Mutation {
    Drop,
    Text,
    Number(f64),
    Twice,
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        Just(Mutation::Drop),
        Just(Mutation::Text),
        Just(Mutation::Twice),
        prop_oneof![
            Just(f64::NAN),
            Just(f64::INFINITY),
            Just(-1.0),
            Just(0.0),
            Just(1e300),
            Just(-273.16),
            -1e4..1e4f64,
        ]
        .prop_map(Mutation::Number),
    ]
}

fn configs() -> Vec<std::path::PathBuf> {
    let dir = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs"));
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    files
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    #[test]
    fn a_mutated_config_is_checked_without_a_panic_and_refused_with_its_place(
        file in 0usize..64,
        leaf in 0usize..4096,
        change in mutation(),
    ) {
        let files = configs();
        let original = &files[file % files.len()];
        let text = std::fs::read_to_string(original).unwrap();
        let mut doc = Value::Table(text.parse::<Table>().unwrap());
        let mut keys = vec![];
        leaves(&doc, &mut vec![], &mut keys);
        let key = keys[leaf % keys.len()].clone();
        let mutated = match &change {
            Mutation::Twice => {
                // A table header written twice, as a hand edit might.
                let header = text.lines().find(|l| l.starts_with('[') && !l.starts_with("[["));
                match header {
                    Some(h) => format!("{text}\n{h}\n"),
                    None => format!("{text}\n[sample]\n[sample]\n"),
                }
            }
            _ => {
                let (last, parent) = key.split_last().unwrap();
                match (&change, at(&mut doc, parent)) {
                    (Mutation::Drop, Value::Table(t)) => { t.remove(last); }
                    (Mutation::Drop, Value::Array(a)) => { a.remove(last.parse().unwrap()); }
                    (Mutation::Text, v) => *at(v, std::slice::from_ref(last)) = Value::String("x".into()),
                    (Mutation::Number(x), v) => *at(v, std::slice::from_ref(last)) = Value::Float(*x),
                    _ => unreachable!(),
                }
                toml::to_string(&doc).unwrap()
            }
        };
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(original.file_name().unwrap());
        std::fs::write(&path, &mutated).unwrap();
        match Prepared::new(&path, false, Shard::ALL, None) {
            Ok(_) => {}
            Err(e) => {
                let message = e.to_string();
                let shown = path.display().to_string();
                // A law named by a shipped file is made by a calibration run, not shipped.
                let names_place = message.contains("key `") || message.contains(&format!("{shown}:"));
                prop_assert!(
                    message.contains(&shown) && names_place,
                    "{key:?} {change:?}: {message}"
                );
            }
        }
    }
}
