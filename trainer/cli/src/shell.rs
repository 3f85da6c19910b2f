//! Command lines as bash reads them: for the Slurm script and a run's command.txt.

/// `text` in single quotes for bash.
pub fn quote(text: &str) -> String {
    format!("'{}'", text.replace('\'', r"'\''"))
}

/// `words` as one bash command line, quoting only the words that need it.
pub fn command_line(words: &[String]) -> String {
    let plain = |w: &str| {
        !w.is_empty()
            && w.chars()
                .all(|c| c.is_ascii_alphanumeric() || "_-./=:,+@%".contains(c))
    };
    let quoted: Vec<String> = words
        .iter()
        .map(|w| if plain(w) { w.clone() } else { quote(w) })
        .collect();
    quoted.join(" ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn words_are_quoted_for_bash_where_needed() {
        assert_eq!(quote("it's"), r"'it'\''s'");
        let words = ["trainer", "fit", "a b.fmu", "--set", "hidden=[64]", ""].map(String::from);
        assert_eq!(
            command_line(&words),
            "trainer fit 'a b.fmu' --set 'hidden=[64]' ''"
        );
    }
}
