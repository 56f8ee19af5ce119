//! `--seeds`: `1-20`, `3`, `1,4,7`, `1-5,9`.

/// The most runs one batch takes: a typo like `1-1000000000` is an error, not a batch
/// that never ends.
pub const MAX_SEEDS: u64 = 100_000;

/// The seeds a list names, in its order; every seed once.
pub fn parse(list: &str) -> Result<Vec<u64>, String> {
    let number = |s: &str, item: &str| -> Result<u64, String> {
        s.trim().parse::<u64>().map_err(|_| {
            format!(
                "--seeds {list:?}: {:?} in {item:?} is not a seed (a whole number from 0 to {})",
                s.trim(),
                u64::MAX
            )
        })
    };
    let mut seeds = Vec::new();
    for item in list.split(',') {
        if item.trim().is_empty() {
            return Err(format!(
                "--seeds {list:?}: an empty item; give seeds like 1-20, 3, 1,4,7 or 1-5,9"
            ));
        }
        let (first, last) = match item.split_once('-') {
            Some((a, b)) => (number(a, item)?, number(b, item)?),
            None => {
                let n = number(item, item)?;
                (n, n)
            }
        };
        if last < first {
            return Err(format!(
                "--seeds {list:?}: {:?} goes down; write the range as {last}-{first}",
                item.trim()
            ));
        }
        if (last - first) as u128 + seeds.len() as u128 >= MAX_SEEDS as u128 {
            return Err(format!(
                "--seeds {list:?}: more than {MAX_SEEDS} runs in one batch"
            ));
        }
        seeds.extend(first..=last);
    }
    let mut sorted = seeds.clone();
    sorted.sort_unstable();
    if let Some(w) = sorted.windows(2).find(|w| w[0] == w[1]) {
        return Err(format!(
            "--seeds {list:?}: seed {} is named twice (each seed is one run and one run directory)",
            w[0]
        ));
    }
    Ok(seeds)
}

/// The seeds as a short list again (`1-5,9`), for the batch's report.
pub fn describe(seeds: &[u64]) -> String {
    let mut parts = Vec::new();
    let mut i = 0;
    while i < seeds.len() {
        let mut j = i;
        while j + 1 < seeds.len() && seeds[j].checked_add(1) == Some(seeds[j + 1]) {
            j += 1;
        }
        parts.push(if j > i {
            format!("{}-{}", seeds[i], seeds[j])
        } else {
            seeds[i].to_string()
        });
        i = j + 1;
    }
    parts.join(",")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_single_seeds_and_lists_of_both() {
        assert_eq!(parse("1-20").unwrap(), (1..=20).collect::<Vec<_>>());
        assert_eq!(parse("3").unwrap(), [3]);
        assert_eq!(parse("1,4,7").unwrap(), [1, 4, 7]);
        assert_eq!(parse("1-5,9").unwrap(), [1, 2, 3, 4, 5, 9]);
        assert_eq!(parse(" 9 , 0-1 ").unwrap(), [9, 0, 1]);
        assert_eq!(parse("5-5").unwrap(), [5]);
        let top = u64::MAX.to_string();
        assert_eq!(parse(&top).unwrap(), [u64::MAX]);
    }

    #[test]
    fn bad_lists_say_what_is_wrong() {
        let err = |s: &str| parse(s).unwrap_err();
        assert!(err("").contains("empty item"));
        assert!(err("1,,2").contains("empty item"));
        assert!(err("a").contains("\"a\" in \"a\" is not a seed"));
        assert!(err("1-").contains("is not a seed"));
        assert!(err("-3").contains("is not a seed"));
        assert!(err("1-2-3").contains("is not a seed"));
        assert!(err("20-1").contains("write the range as 1-20"));
        assert!(err("1-5,3").contains("seed 3 is named twice"));
        assert!(err("0-18446744073709551615").contains("more than 100000 runs"));
        assert!(err("99999999999999999999").contains("is not a seed"));
    }

    #[test]
    fn seeds_are_described_as_ranges_again() {
        assert_eq!(describe(&[1, 2, 3, 4, 5, 9]), "1-5,9");
        assert_eq!(describe(&[3]), "3");
        assert_eq!(describe(&[1, 4, 7]), "1,4,7");
        assert_eq!(
            describe(&[u64::MAX - 1, u64::MAX, 0]),
            format!("{}-{},0", u64::MAX - 1, u64::MAX)
        );
        assert_eq!(describe(&[]), "");
    }
}
