//! "Did you mean …?": the known name closest to a misspelt one, for every message that
//! refuses a name (scene keys, trace keys, `--require`, `--pixels`).

/// The known name closest to `name`: the nearest by edits, at most one edit away (two
/// for names of five or more characters: `centre` → `center`, `colour` → `color`,
/// `direction_lectur` → `direction_lecture`); else one it is a prefix of or that is a
/// prefix of it (`fov` → `fov_y`, `cam` → `camera`), the longest such.
pub fn closest<'k>(name: &str, known: &[&'k str]) -> Option<&'k str> {
    let name = name.to_lowercase();
    if name.is_empty() || name.chars().count() > 64 {
        return None;
    }
    let limit = if name.chars().count() >= 5 { 2 } else { 1 };
    let near = known
        .iter()
        .map(|&k| (k, edit_distance(&name, &k.to_lowercase())))
        .filter(|&(_, d)| d <= limit)
        .min_by_key(|&(_, d)| d)
        .map(|(k, _)| k);
    near.or_else(|| {
        known
            .iter()
            .filter(|k| {
                let k = k.to_lowercase();
                k.starts_with(name.as_str()) || name.starts_with(k.as_str())
            })
            .max_by_key(|k| k.len())
            .copied()
    })
}

/// Levenshtein distance, by characters (the two-row dynamic programme).
pub fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut row = vec![i + 1; b.len() + 1];
        for (j, &cb) in b.iter().enumerate() {
            row[j + 1] = (prev[j] + usize::from(ca != cb))
                .min(prev[j + 1] + 1)
                .min(row[j] + 1);
        }
        prev = row;
    }
    prev[b.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closest_names() {
        assert_eq!(closest("al", &["all"]), Some("all"));
        assert_eq!(closest("cprime", &["c_prime", "center"]), Some("c_prime"));
        assert_eq!(closest("wibble", &["center"]), None);
        assert_eq!(
            closest("direction_lectur", &["direction", "direction_lecture"]),
            Some("direction_lecture")
        );
        assert_eq!(closest("cam", &["camera", "ray"]), Some("camera"));
        assert_eq!(edit_distance("kitten", "sitting"), 3);
    }
}
