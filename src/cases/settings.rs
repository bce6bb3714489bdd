//! `KEY=VALUE` settings applied on top of a case file (`sedlbm reproduce STUDY --set KEY=VALUE`):
//! one reading or parameter for every run of a study, e.g.
//! `physics.closures.stress_gradient_gravity=domain_average`.
//!
//! A key must be one of the case-file reference ([`super::reference::KEYS`]); the value is read
//! as a TOML value (`true`, `0.5`, `"off"`) or, if it is not one, as a bare string (`off`), and
//! the changed case is parsed again, so an unknown value is refused with the same message (and
//! suggestion) as in a case file.

use super::file::CaseFile;
use super::reference::KEYS;

/// One `KEY=VALUE` setting.
#[derive(Clone, Debug, PartialEq)]
pub struct Setting {
    /// The dotted key, e.g. `physics.compensation`.
    pub key: String,
    /// The value as TOML.
    pub value: toml::Value,
    /// The text it was read from (`KEY=VALUE`), for reports and manifests.
    pub text: String,
}

impl Setting {
    /// Reads `KEY=VALUE`; an unknown key is refused with the closest valid one.
    pub fn parse(text: &str) -> Result<Self, String> {
        let Some((key, raw)) = text.split_once('=') else {
            return Err(format!(
                "--set {text}: expected KEY=VALUE, e.g. physics.closures.lift=off"
            ));
        };
        let (key, raw) = (key.trim(), raw.trim());
        if raw.is_empty() {
            return Err(format!("--set {text}: the value of {key} is empty"));
        }
        if !KEYS.iter().any(|k| k.key == key) {
            let closest = KEYS
                .iter()
                .map(|k| (strsim::normalized_damerau_levenshtein(key, k.key), k.key))
                .filter(|(score, _)| *score > 0.5)
                .max_by(|a, b| a.0.total_cmp(&b.0))
                .map_or(String::new(), |(_, k)| format!("; did you mean {k}?"));
            return Err(format!(
                "--set {text}: unknown key '{key}'{closest} (the keys are those of `sedlbm case`)"
            ));
        }
        // a TOML value, or else a bare word read as a string (off -> "off")
        let value = toml::from_str::<toml::Table>(&format!("v = {raw}"))
            .ok()
            .and_then(|mut t| t.remove("v"))
            .unwrap_or_else(|| toml::Value::String(raw.to_string()));
        Ok(Self {
            key: key.to_string(),
            value,
            text: format!("{key}={raw}"),
        })
    }

    /// `case` with this setting; a value the key does not accept is refused with the case-file
    /// parser's message.
    pub fn apply(&self, case: &CaseFile) -> Result<CaseFile, String> {
        let mut root = match toml::Value::try_from(case) {
            Ok(toml::Value::Table(t)) => t,
            _ => return Err("a case file does not serialise as a table (a defect)".into()),
        };
        let parts: Vec<&str> = self.key.split('.').collect();
        let (last, path) = parts.split_last().expect("a key has a name");
        let mut table = &mut root;
        for part in path {
            table = table
                .entry(part.to_string())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()))
                .as_table_mut()
                .ok_or_else(|| format!("--set {}: {part} is not a section", self.text))?;
        }
        // an integer where the case holds a number of Stokes times or a ratio is that number
        let value = match (table.get(*last), &self.value) {
            (Some(toml::Value::Float(_)), toml::Value::Integer(i)) => toml::Value::Float(*i as f64),
            _ => self.value.clone(),
        };
        table.insert(last.to_string(), value);
        let text = toml::to_string(&root).map_err(|e| format!("--set {}: {e}", self.text))?;
        let changed =
            CaseFile::parse(&text, &format!("--set {}", self.text)).map_err(|e| e.to_string())?;
        crate::cases::derive(&changed.inputs()).map_err(|e| format!("--set {}: {e}", self.text))?;
        Ok(changed)
    }

    /// The value `case` has at this setting's key (`None` where the key is left out).
    pub fn current(&self, case: &CaseFile) -> Option<toml::Value> {
        let mut value = toml::Value::try_from(case).ok()?;
        for part in self.key.split('.') {
            value = value.as_table_mut()?.remove(part)?;
        }
        Some(value)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particles::closures::{LiftModel, StressGradientGravity};

    #[test]
    fn settings_change_one_key_and_refuse_unknown_keys_and_values() {
        let base = CaseFile::default();
        let s = Setting::parse("physics.closures.stress_gradient_gravity=domain_average").unwrap();
        let c = s.apply(&base).unwrap();
        assert_eq!(
            c.physics.closures.stress_gradient_gravity,
            StressGradientGravity::DomainAverage
        );
        let mut expected = base.clone();
        expected.physics.closures.stress_gradient_gravity = StressGradientGravity::DomainAverage;
        assert_eq!(c, expected, "only that key changes");
        // quoted strings, booleans, integers into floats
        let c = Setting::parse("physics.closures.lift = \"off\"")
            .unwrap()
            .apply(&base)
            .unwrap();
        assert_eq!(c.physics.closures.lift, LiftModel::Off);
        let c = Setting::parse("physics.self_correction=true")
            .unwrap()
            .apply(&base)
            .unwrap();
        assert!(c.physics.self_correction);
        let c = Setting::parse("numerics.steps_per_stokes=50")
            .unwrap()
            .apply(&base)
            .unwrap();
        assert_eq!(c.numerics.steps_per_stokes, 50.0);
        // optional keys left out of the base can be set
        let c = Setting::parse("run.output_every_stokes=10")
            .unwrap()
            .apply(&base)
            .unwrap();
        assert_eq!(c.run.output_every_stokes, Some(10.0));
        assert_eq!(
            Setting::parse("run.output_every_stokes=10")
                .unwrap()
                .current(&c),
            Some(toml::Value::Float(10.0))
        );
        // refused: unknown key (with a suggestion), unknown value, out of range, no '='
        let e = Setting::parse("physics.closures.stress_gradient=dropped").unwrap_err();
        assert!(
            e.contains("unknown key") && e.contains("stress_gradient_gravity"),
            "{e}"
        );
        let e = Setting::parse("physics.closures.lift=of")
            .unwrap()
            .apply(&base)
            .unwrap_err();
        assert!(e.contains("unknown variant") && e.contains("`off`"), "{e}");
        let e = Setting::parse("physics.re_p=-1")
            .unwrap()
            .apply(&base)
            .unwrap_err();
        assert!(e.contains("re_p") || e.contains("Re_p"), "{e}");
        assert!(Setting::parse("physics.closures.lift").is_err());
        assert!(Setting::parse("physics.closures.lift=").is_err());
        let e = Setting::parse("physics.self_correction=maybe")
            .unwrap()
            .apply(&base)
            .unwrap_err();
        assert!(e.contains("self_correction"), "{e}");
    }
}
