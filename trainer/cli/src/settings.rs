//! Config settings from `trainer fit`'s command line: `--set KEY=VALUE` and the flags that are
//! shorthands for one key (`--seed` is `--set seed=...`), applied over the defaults and `--config`
//! for a new run, or over the checkpoint's config on `--resume`, where [`on_resume`] is the one
//! rule of which keys may change.

use anyhow::{bail, Context};
use sac::Config;

/// What `--resume` allows for a config key.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum OnResume {
    /// The key shapes the learning: a resumed run keeps it.
    Kept,
    /// When to stop, evaluate or checkpoint, and on how many threads: none of it touches the
    /// learning, so the run stays bit-identical to an uninterrupted one.
    Schedule,
    /// The product numerics (`matmul`): a resumed run may change them when asked by name.
    Explicit,
}

/// The keys a resumed run may change; every other key is [`OnResume::Kept`].
const CHANGEABLE: [(&str, OnResume); 6] = [
    ("total_steps", OnResume::Schedule),
    ("eval_interval", OnResume::Schedule),
    ("eval_episodes", OnResume::Schedule),
    ("checkpoint_interval", OnResume::Schedule),
    ("threads", OnResume::Schedule),
    ("matmul", OnResume::Explicit),
];

/// What `--resume` allows for `key`.
fn on_resume(key: &str) -> OnResume {
    CHANGEABLE
        .iter()
        .find(|(k, _)| *k == key)
        .map_or(OnResume::Kept, |&(_, rule)| rule)
}

/// One setting of the command line: a config key, its TOML value, and how the user wrote it.
#[derive(Clone, Debug, PartialEq)]
pub struct Setting {
    /// The config key.
    pub key: String,
    /// Its value.
    pub value: toml::Value,
    /// The flag (`--seed`) or the `--set KEY=VALUE` it came from, for messages.
    pub source: String,
}

impl Setting {
    /// The setting of a flag that stands for `key`.
    pub fn flag(flag: &str, key: &str, value: toml::Value) -> Setting {
        Setting {
            key: key.into(),
            value,
            source: flag.into(),
        }
    }

    /// Parses `--set KEY=VALUE`: VALUE is TOML (`128`, `[64, 64]`, `"f32"`), or else the text
    /// itself as a string (`matmul=f32`). The key must be a config field and the value of its type.
    pub fn parse(pair: &str) -> anyhow::Result<Setting> {
        let source = format!("--set {pair:?}");
        let (key, text) = pair
            .split_once('=')
            .with_context(|| format!("{source}: expected KEY=VALUE"))?;
        let (key, text) = (key.trim(), text.trim());
        let value = match format!("v = {text}").parse::<toml::Table>() {
            Ok(mut doc) => doc.remove("v").expect("the one key"),
            Err(_) => toml::Value::String(text.into()),
        };
        let alone = toml::Table::from_iter([(key.to_string(), value.clone())]);
        // the field's name and type only; ranges and combinations are checked on the whole config
        toml::Value::Table(alone)
            .try_into::<Config>()
            .with_context(|| source.clone())?;
        Ok(Setting {
            key: key.into(),
            value,
            source,
        })
    }
}

/// Parses a config enum's word (`sac2018`) as the config file spells it: a clap value parser.
pub fn word<T: serde::de::DeserializeOwned>(text: &str) -> Result<T, String> {
    use serde::de::value::StrDeserializer;
    T::deserialize(StrDeserializer::<serde::de::value::Error>::new(text)).map_err(|e| e.to_string())
}

/// Applies `settings` in order over `table` (later ones win) and builds the config.
pub fn apply(mut table: toml::Table, settings: &[Setting]) -> anyhow::Result<Config> {
    for setting in settings {
        table.insert(setting.key.clone(), setting.value.clone());
    }
    Ok(Config::from_toml(&toml::to_string(&table)?)?)
}

/// Applies `settings` over a resumed run's `config`, refusing by name any that changes a kept key.
pub fn apply_on_resume(config: &Config, settings: &[Setting]) -> anyhow::Result<Config> {
    if let Some(kept) = settings
        .iter()
        .find(|s| on_resume(&s.key) == OnResume::Kept)
    {
        let what = match kept.source.starts_with("--set") {
            true => format!("`{}`", kept.key),
            false => kept.source.clone(),
        };
        let changeable: Vec<&str> = CHANGEABLE
            .iter()
            .filter(|(_, rule)| *rule == OnResume::Schedule)
            .map(|(key, _)| *key)
            .collect();
        bail!(
            "--resume keeps the run's config: {what} cannot change (only {}, or matmul explicitly)",
            changeable.join(", ")
        );
    }
    let mut config = apply(config.to_toml().parse()?, settings)?;
    config.matmul = config.matmul.resolved();
    Ok(config)
}

/// Whether two configs describe the same learning: equal but for the [`OnResume::Schedule`]
/// keys (when to stop, evaluate, checkpoint, and the thread count), which change no bit.
pub fn same_learning(a: &Config, b: &Config) -> bool {
    let learning = |config: &Config| -> Option<toml::Table> {
        let mut table: toml::Table = config.to_toml().parse().ok()?;
        table.retain(|key, _| on_resume(key) != OnResume::Schedule);
        Some(table)
    };
    let (a, b) = (learning(a), learning(b));
    a.is_some() && a == b
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_same_learning_ignores_only_the_schedule() {
        let base = Config::default();
        let scheduled = Config {
            threads: sac::Threads::Count(1),
            total_steps: 7,
            eval_episodes: 3,
            ..base.clone()
        };
        assert!(same_learning(&base, &scheduled));
        let other = Config {
            gamma: 0.9,
            ..base.clone()
        };
        assert!(!same_learning(&base, &other));
    }

    #[test]
    fn set_takes_toml_or_a_bare_word_and_checks_the_field() {
        let set = |pair| Setting::parse(pair).map(|s| (s.key, s.value));
        assert_eq!(
            set("batch_size = 128").unwrap(),
            ("batch_size".into(), toml::Value::Integer(128))
        );
        assert_eq!(
            set("matmul=f32").unwrap(),
            ("matmul".into(), toml::Value::String("f32".into()))
        );
        for (bad, named) in [
            ("gamma", "expected KEY=VALUE"),
            ("batch_sise=3", "batch_sise"),
            ("eval_episodes=two", "eval_episodes=two"),
        ] {
            let error = format!("{:#}", Setting::parse(bad).unwrap_err());
            assert!(error.contains(named), "{bad}: {error}");
        }
    }

    #[test]
    fn a_resume_changes_only_the_schedule_and_matmul() {
        let config = Config::default();
        let schedule = [
            Setting::flag("--total-steps", "total_steps", toml::Value::Integer(7)),
            Setting::parse("checkpoint_interval=5").unwrap(),
            Setting::parse("matmul=f32").unwrap(),
        ];
        let resumed = apply_on_resume(&config, &schedule).unwrap();
        assert_eq!((resumed.total_steps, resumed.checkpoint_interval), (7, 5));
        for (setting, named) in [
            (
                Setting::parse("gamma=0.5").unwrap(),
                "`gamma` cannot change",
            ),
            (
                Setting::flag("--seed", "seed", toml::Value::Integer(9)),
                "--seed cannot change",
            ),
        ] {
            let error = apply_on_resume(&config, &[setting])
                .unwrap_err()
                .to_string();
            assert!(error.contains(named), "{error}");
        }
    }
}
