//! Bounded integer arguments: a count a user sets is parsed with its bound, so that a
//! typo (`--frames 18446744073709551615`) is a usage error naming the bound, never a
//! panic or gigabytes of memory. Each bound is said in the argument's `--help`.

/// Parses a `usize` in `MIN..=MAX`.
pub fn in_range<const MIN: usize, const MAX: usize>(s: &str) -> Result<usize, String> {
    let v: usize = s
        .trim()
        .parse()
        .map_err(|_| format!("`{s}` is not a whole number in {MIN}..={MAX}"))?;
    if (MIN..=MAX).contains(&v) {
        Ok(v)
    } else {
        Err(format!("{v} is not in {MIN}..={MAX}"))
    }
}

#[cfg(test)]
mod tests {
    use super::in_range;

    #[test]
    fn bounds_are_inclusive_and_named() {
        assert_eq!(in_range::<2, 10>("2"), Ok(2));
        assert_eq!(in_range::<2, 10>("10"), Ok(10));
        assert_eq!(in_range::<2, 10>("11").unwrap_err(), "11 is not in 2..=10");
        assert!(
            in_range::<0, 10>("18446744073709551616")
                .unwrap_err()
                .contains("0..=10")
        );
        assert!(in_range::<0, 10>("-1").is_err());
    }
}
