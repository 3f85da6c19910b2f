//! The grid of a sweep: `--grid key=v1,v2` options, expanded into their Cartesian product or,
//! for a sensitivity study, into the defaults plus one changed key at a time.

use anyhow::bail;

/// One `--grid` option: a config key and the values it takes.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    /// A `trainer fit` config key (passed as `--set key=value`).
    pub key: String,
    /// TOML values, as written.
    pub values: Vec<String>,
}

impl std::str::FromStr for Axis {
    type Err = anyhow::Error;

    /// `key=v1,v2,...`; commas inside brackets belong to the value (`hidden=[64,64],[256,256]`).
    fn from_str(text: &str) -> anyhow::Result<Axis> {
        let Some((key, values)) = text.split_once('=') else {
            bail!("--grid {text:?}: expected key=v1,v2,...")
        };
        let (key, mut parts, mut depth, mut current) =
            (key.trim(), Vec::new(), 0i32, String::new());
        for c in values.chars() {
            match c {
                '[' | '{' => depth += 1,
                ']' | '}' => depth -= 1,
                _ => {}
            }
            if c == ',' && depth == 0 {
                parts.push(std::mem::take(&mut current));
            } else {
                current.push(c);
            }
        }
        parts.push(current);
        let values: Vec<String> = parts.iter().map(|v| v.trim().to_string()).collect();
        if key.is_empty() || values.iter().any(String::is_empty) || depth != 0 {
            bail!("--grid {text:?}: expected key=v1,v2,... with non-empty values and balanced brackets");
        }
        Ok(Axis {
            key: key.to_string(),
            values,
        })
    }
}

/// One grid point: a value for every axis, in axis order.
#[derive(Clone, Debug, PartialEq)]
pub struct Point {
    /// `(key, value)` pairs.
    pub settings: Vec<(String, String)>,
}

/// The label of the point that changes nothing (the baseline of a one-at-a-time sweep).
pub const DEFAULTS: &str = "defaults";

impl Point {
    /// `key=value key=value`, for tables and legends.
    pub fn label(&self) -> String {
        let pairs: Vec<String> = self
            .settings
            .iter()
            .map(|(k, v)| format!("{k}={v}"))
            .collect();
        if pairs.is_empty() {
            DEFAULTS.to_string()
        } else {
            pairs.join(" ")
        }
    }

    /// The label as a folder name: anything but letters, digits, `.` and `-` becomes `_`.
    pub fn folder(&self) -> String {
        let label = self.label().replace('=', "-");
        label
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || c == '.' || c == '-' {
                    c
                } else {
                    '_'
                }
            })
            .collect()
    }
}

/// Every combination of the axes' values, the last axis varying fastest.
pub fn points(axes: &[Axis]) -> Vec<Point> {
    axes.iter()
        .fold(vec![Point { settings: vec![] }], |points, axis| {
            points
                .iter()
                .flat_map(|p| {
                    axis.values.iter().map(move |v| {
                        let mut settings = p.settings.clone();
                        settings.push((axis.key.clone(), v.clone()));
                        Point { settings }
                    })
                })
                .collect()
        })
}

/// The defaults, then every axis value on its own (all other keys at their defaults).
pub fn one_at_a_time(axes: &[Axis]) -> Vec<Point> {
    let changed = axes.iter().flat_map(|axis| {
        axis.values.iter().map(|v| Point {
            settings: vec![(axis.key.clone(), v.clone())],
        })
    });
    std::iter::once(Point { settings: vec![] })
        .chain(changed)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axes_parse_and_expand_in_order() {
        let gamma: Axis = "gamma=0.9, 0.99".parse().unwrap();
        let hidden: Axis = "hidden=[64,64],[256]".parse().unwrap();
        assert_eq!(hidden.values, ["[64,64]", "[256]"]);
        let grid = points(&[gamma, hidden]);
        let labels: Vec<String> = grid.iter().map(Point::label).collect();
        assert_eq!(
            labels,
            [
                "gamma=0.9 hidden=[64,64]",
                "gamma=0.9 hidden=[256]",
                "gamma=0.99 hidden=[64,64]",
                "gamma=0.99 hidden=[256]"
            ]
        );
        assert_eq!(grid[0].folder(), "gamma-0.9_hidden-_64_64_");
        assert_eq!(points(&[])[0].label(), "defaults");
    }

    #[test]
    fn one_at_a_time_changes_one_key_per_point() {
        let axes: Vec<Axis> = ["gamma=0.9,0.999", "critics=1"]
            .iter()
            .map(|a| a.parse().unwrap())
            .collect();
        let labels: Vec<String> = one_at_a_time(&axes).iter().map(Point::label).collect();
        assert_eq!(
            labels,
            ["defaults", "gamma=0.9", "gamma=0.999", "critics=1"]
        );
    }

    #[test]
    fn malformed_axes_are_named() {
        for bad in [
            "gamma",
            "gamma=",
            "gamma=0.9,,0.99",
            "=1,2",
            "hidden=[64,64",
        ] {
            let error = bad.parse::<Axis>().unwrap_err().to_string();
            assert!(error.contains(bad), "{bad}: {error}");
        }
    }
}
