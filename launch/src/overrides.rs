//! `--set key=value`: a scenario setting changed on the command line, by
//! its dotted TOML path (`controllers.lmpc.np=20`, `experiments[0].controllers=["lmpc"]`),
//! applied to the scenario's text before it is validated.

use anyhow::{Context, Result, anyhow, bail};
use toml_edit::{DocumentMut, Item, TableLike, Value};

/// One step of a dotted path: a key, and an index into the array under it.
struct Segment<'a> {
    key: &'a str,
    index: Option<usize>,
}

/// `src` with every `key=value` of `overrides` set, in order. A source that
/// is not TOML is returned as it is: the scenario's parser reports it with
/// its line.
pub fn apply(src: &str, overrides: &[String]) -> Result<String> {
    if overrides.is_empty() {
        return Ok(src.to_string());
    }
    let Ok(mut doc) = src.parse::<DocumentMut>() else {
        return Ok(src.to_string());
    };
    for arg in overrides {
        let (path, value) = parse_arg(arg)?;
        set(doc.as_table_mut(), &path, value).with_context(|| format!("--set '{arg}'"))?;
    }
    Ok(doc.to_string())
}

/// `key=value` as a path and a TOML value.
fn parse_arg(arg: &str) -> Result<(Vec<Segment<'_>>, Value)> {
    let (key, value) = arg
        .split_once('=')
        .ok_or_else(|| anyhow!("--set '{arg}': expected key=value"))?;
    let key = key.trim();
    if key.is_empty() {
        bail!("--set '{arg}': the key before '=' is empty");
    }
    let path = key
        .split('.')
        .map(segment)
        .collect::<Result<Vec<_>>>()
        .with_context(|| format!("--set '{arg}'"))?;
    let value = parse_value(value.trim()).with_context(|| format!("--set '{arg}'"))?;
    Ok((path, value))
}

/// `name` or `name[N]`.
fn segment(s: &str) -> Result<Segment<'_>> {
    let (key, index) = match s.split_once('[') {
        None => (s, None),
        Some((key, rest)) => {
            let n = rest
                .strip_suffix(']')
                .and_then(|n| n.parse().ok())
                .ok_or_else(|| anyhow!("'{s}': an index is written name[N]"))?;
            (key, Some(n))
        }
    };
    if key.is_empty() {
        bail!("empty key in the path");
    }
    Ok(Segment { key, index })
}

/// A TOML value; a bare word that is not one (`full`) is a string.
fn parse_value(v: &str) -> Result<Value> {
    let parsed = format!("x = {v}")
        .parse::<DocumentMut>()
        .ok()
        .and_then(|d| d.get("x").and_then(Item::as_value).cloned());
    match parsed {
        Some(mut value) => {
            value.decor_mut().clear();
            Ok(value)
        }
        None if v.starts_with(['[', '{', '"', '\'']) || v.is_empty() => {
            bail!("'{v}' is not a TOML value")
        }
        None => Ok(Value::from(v)),
    }
}

/// Sets `value` at `path` under `table`, creating the tables on the way.
fn set(table: &mut dyn TableLike, path: &[Segment], value: Value) -> Result<()> {
    let (last, parents) = path.split_last().expect("a key is never empty");
    let mut table = table;
    for seg in parents {
        table = child(table, seg)?;
    }
    match last.index {
        None => {
            table.insert(last.key, Item::Value(value));
            Ok(())
        }
        Some(i) => match table.get_mut(last.key) {
            Some(Item::Value(Value::Array(a))) if i < a.len() => {
                a.replace(i, value);
                Ok(())
            }
            Some(Item::ArrayOfTables(a)) if i < a.len() => match value {
                Value::InlineTable(t) => {
                    *a.get_mut(i).expect("i < len") = t.into_table();
                    Ok(())
                }
                _ => bail!(
                    "{}[{i}] is a table: give one ({{ … }}) or set its keys",
                    last.key
                ),
            },
            Some(item) => bail!("{}", past_end(last.key, i, item)),
            None => bail!("there is no {} to index", last.key),
        },
    }
}

/// The table at `seg` under `table` (made when it is a missing key).
fn child<'a>(table: &'a mut dyn TableLike, seg: &Segment) -> Result<&'a mut dyn TableLike> {
    let Some(i) = seg.index else {
        let item = table.entry(seg.key).or_insert_with(|| {
            let mut t = toml_edit::Table::new();
            t.set_implicit(true);
            Item::Table(t)
        });
        return item
            .as_table_like_mut()
            .ok_or_else(|| anyhow!("{} is not a table", seg.key));
    };
    let item = table
        .get_mut(seg.key)
        .ok_or_else(|| anyhow!("there is no {} to index", seg.key))?;
    let why = past_end(seg.key, i, item);
    let found: Option<&mut dyn TableLike> = match item {
        Item::ArrayOfTables(a) => a.get_mut(i).map(|t| t as &mut dyn TableLike),
        Item::Value(Value::Array(a)) => a
            .get_mut(i)
            .and_then(Value::as_inline_table_mut)
            .map(|t| t as &mut dyn TableLike),
        _ => None,
    };
    found.ok_or_else(|| anyhow!("{why}"))
}

/// Why `key[i]` is not there.
fn past_end(key: &str, i: usize, item: &Item) -> String {
    let len = match item {
        Item::ArrayOfTables(a) => a.len(),
        Item::Value(Value::Array(a)) => a.len(),
        _ => return format!("{key} is not an array"),
    };
    format!(
        "{key}[{i}] is past the end ({key} has {})",
        crate::count(len, "entry")
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    const SRC: &str = "name = \"s\"\n\n[reference]\nduration_s = 5.0 # short\n\n[[experiments]]\nname = \"a\"\ncontrollers = [\"nmpc\"]\n";

    fn set1(arg: &str) -> Result<String> {
        apply(SRC, &[arg.to_string()])
    }

    #[test]
    fn sets_existing_and_new_keys_by_path() {
        let out = set1("reference.duration_s=10").unwrap();
        let doc: toml::Table = toml::from_str(&out).unwrap();
        assert_eq!(doc["reference"]["duration_s"].as_integer(), Some(10));
        let out = set1("controllers.lmpc.np=20").unwrap();
        let doc: toml::Table = toml::from_str(&out).unwrap();
        assert_eq!(doc["controllers"]["lmpc"]["np"].as_integer(), Some(20));
        assert_eq!(doc["name"].as_str(), Some("s"));
    }

    #[test]
    fn indexes_an_array_of_tables_and_refuses_past_its_end() {
        let out = set1("experiments[0].controllers=[\"lmpc\", \"fbl-lmpc\"]").unwrap();
        let doc: toml::Table = toml::from_str(&out).unwrap();
        let c = doc["experiments"][0]["controllers"].as_array().unwrap();
        assert_eq!(c.len(), 2);
        let e = set1("experiments[1].name=b").unwrap_err();
        assert!(
            format!("{e:#}").contains("experiments[1] is past the end (experiments has 1 entry)"),
            "{e:#}"
        );
    }

    #[test]
    fn replaces_an_element_of_an_array() {
        let out = set1("experiments[0]={ name = \"b\", controllers = [\"lmpc\"] }").unwrap();
        let doc: toml::Table = toml::from_str(&out).unwrap();
        assert_eq!(doc["experiments"][0]["name"].as_str(), Some("b"));
        let e = format!("{:#}", set1("experiments[0]=3").unwrap_err());
        assert!(e.contains("experiments[0] is a table"), "{e}");
        let out = set1("experiments[0].controllers[0]=fbl-lmpc").unwrap();
        let doc: toml::Table = toml::from_str(&out).unwrap();
        assert_eq!(
            doc["experiments"][0]["controllers"][0].as_str(),
            Some("fbl-lmpc")
        );
    }

    #[test]
    fn a_bare_word_is_a_string_and_malformed_values_are_refused() {
        let out = set1("plant.model=full").unwrap();
        let doc: toml::Table = toml::from_str(&out).unwrap();
        assert_eq!(doc["plant"]["model"].as_str(), Some("full"));
        assert!(set1("experiments[0].controllers=[\"lmpc\"").is_err());
    }

    #[test]
    fn malformed_arguments_name_the_argument() {
        for (arg, why) in [
            ("np20", "expected key=value"),
            ("=3", "key before '=' is empty"),
            ("a..b=1", "empty key"),
        ] {
            let e = format!("{:#}", set1(arg).unwrap_err());
            assert!(e.contains(&format!("'{arg}'")) && e.contains(why), "{e}");
        }
    }

    #[test]
    fn a_value_is_not_a_table() {
        let e = format!("{:#}", set1("name.x=1").unwrap_err());
        assert!(e.contains("name is not a table"), "{e}");
    }
}
