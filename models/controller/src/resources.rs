//! What a controller FMU carries in `resources/`: the policy file and its sample period.

use std::path::Path;

/// The policy file, as `trainer export` writes it (policy-runtime format, CRC-checked).
pub const POLICY_FILE: &str = "policy.fpol";

/// The sample period in seconds, as decimal text (the plant's communication step).
pub const SAMPLE_PERIOD_FILE: &str = "sample_period.txt";

/// The contents of a controller FMU's `resources/` folder.
#[derive(Clone, Debug, PartialEq)]
pub struct Resources {
    /// The policy file's bytes (not yet validated).
    pub policy: Vec<u8>,
    /// Seconds between two samples, finite and > 0.
    pub sample_period: f64,
}

impl Resources {
    /// Reads `dir/policy.fpol` and `dir/sample_period.txt`; `Err` says which file and why.
    pub fn read(dir: &Path) -> Result<Resources, String> {
        let read = |name: &str| {
            std::fs::read(dir.join(name)).map_err(|e| {
                format!(
                    "cannot read resources/{name} (in {}): {e}; a controller FMU carries its policy there",
                    dir.display()
                )
            })
        };
        let policy = read(POLICY_FILE)?;
        let text = read(SAMPLE_PERIOD_FILE)?;
        let sample_period = parse_sample_period(&text)
            .map_err(|reason| format!("resources/{SAMPLE_PERIOD_FILE}: {reason}"))?;
        Ok(Resources {
            policy,
            sample_period,
        })
    }

    /// Writes the two files into `dir` (which must exist).
    pub fn write(&self, dir: &Path) -> std::io::Result<()> {
        std::fs::write(dir.join(POLICY_FILE), &self.policy)?;
        std::fs::write(
            dir.join(SAMPLE_PERIOD_FILE),
            format!("{:?}\n", self.sample_period),
        )
    }
}

/// A sample period from its text: a finite number of seconds > 0.
pub fn parse_sample_period(bytes: &[u8]) -> Result<f64, String> {
    let text = std::str::from_utf8(bytes).map_err(|_| "not UTF-8 text".to_string())?;
    match text.trim().parse::<f64>() {
        Ok(seconds) if seconds.is_finite() && seconds > 0.0 => Ok(seconds),
        Ok(seconds) => Err(format!(
            "the sample period must be a finite number of seconds > 0, not {seconds}"
        )),
        Err(_) => Err(format!(
            "'{}' is not a number of seconds",
            text.trim().chars().take(40).collect::<String>()
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sample_period_is_a_finite_positive_number_of_seconds() {
        assert_eq!(parse_sample_period(b"0.0165\n"), Ok(0.0165));
        for bad in [&b"0"[..], b"-1", b"inf", b"NaN", b"fast", b"\xff"] {
            assert!(parse_sample_period(bad).is_err(), "{bad:?}");
        }
    }

    #[test]
    fn what_is_written_reads_back_and_a_missing_file_is_named() {
        let dir = tempfile::tempdir().unwrap();
        let resources = Resources {
            policy: b"FPOL".to_vec(),
            sample_period: 0.0165,
        };
        let missing = Resources::read(dir.path()).unwrap_err();
        assert!(
            missing.contains("cannot read resources/policy.fpol"),
            "{missing}"
        );
        resources.write(dir.path()).unwrap();
        assert_eq!(Resources::read(dir.path()), Ok(resources));
    }
}
