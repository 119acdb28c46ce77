//! Parsers of the flag values that are not a single number or a name: colour triples, STD's γ
//! (a number or `inf`) and direction pairs in degrees. `eval` calls them after clap has read
//! the strings, `synth` and `info` through clap's `value_parser`; the messages name the flag and
//! what it takes.
//!
//! Owns: these parsers and [`ArgError`]. Must not touch: the ranges of the parameters (the
//! model's domain checks them, with their own messages).

/// A flag value that could not be read.
#[derive(Debug, thiserror::Error)]
pub enum ArgError {
    /// A part of the value is not a number.
    #[error("--{flag}: '{part}' is not a number")]
    NotANumber {
        /// The flag, without its dashes.
        flag: &'static str,
        /// The part that did not parse.
        part: String,
    },
    /// An r,g,b value with the wrong number of parts.
    #[error("--{flag} takes r,g,b (three numbers) or one number, got {got} values")]
    Channels {
        /// The flag, without its dashes.
        flag: &'static str,
        /// How many comma-separated parts it had.
        got: usize,
    },
    /// γ that is neither a number nor `inf`.
    #[error("--gamma: '{0}' is not a number (or 'inf')")]
    Gamma(String),
    /// A direction pair that is not four finite angles.
    #[error("'{0}': expected four finite angles in degrees, θi,φi,θo,φo")]
    Pair(String),
}

/// "r,g,b", or one number for all three channels.
pub fn rgb(flag: &'static str, s: &str) -> Result<[f64; 3], ArgError> {
    let vals = s
        .split(',')
        .map(str::trim)
        .map(|p| {
            p.parse::<f64>().map_err(|_| ArgError::NotANumber {
                flag,
                part: p.to_string(),
            })
        })
        .collect::<Result<Vec<f64>, _>>()?;
    match vals.as_slice() {
        [v] => Ok([*v; 3]),
        [r, g, b] => Ok([*r, *g, *b]),
        _ => Err(ArgError::Channels {
            flag,
            got: vals.len(),
        }),
    }
}

/// STD's γ: a number, or `inf` (also `infinity`, `+inf`, `none`, `null`, `beckmann`) for the
/// Beckmann limit, which is `None`.
pub fn gamma(s: &str) -> Result<Option<f64>, ArgError> {
    match s.trim().to_ascii_lowercase().as_str() {
        "inf" | "infinity" | "+inf" | "none" | "null" | "beckmann" => Ok(None),
        other => {
            let g: f64 = other.parse().map_err(|_| ArgError::Gamma(s.to_string()))?;
            Ok((g != f64::INFINITY).then_some(g))
        }
    }
}

/// θi,φi,θo,φo in degrees, each finite.
pub fn pair(s: &str) -> Result<[f64; 4], ArgError> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| ArgError::Pair(s.to_string()))?;
    match v.as_slice() {
        [a, b, c, d] if v.iter().all(|x| x.is_finite()) => Ok([*a, *b, *c, *d]),
        _ => Err(ArgError::Pair(s.to_string())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn triples_gammas_and_pairs_parse_or_name_the_fault() {
        assert_eq!(rgb("ks", "0.5").ok(), Some([0.5; 3]));
        assert_eq!(rgb("ks", "1, 2,3").ok(), Some([1.0, 2.0, 3.0]));
        let e = rgb("ks", "1,2").map(|_| ()).unwrap_err().to_string();
        assert!(e.contains("--ks") && e.contains("got 2 values"), "{e}");
        let e = rgb("rho", "x").map(|_| ()).unwrap_err().to_string();
        assert_eq!(e, "--rho: 'x' is not a number");
        assert_eq!(gamma("inf").ok(), Some(None));
        assert_eq!(gamma("3").ok(), Some(Some(3.0)));
        assert!(gamma("two").is_err());
        assert_eq!(pair("0,0,45,180").ok(), Some([0.0, 0.0, 45.0, 180.0]));
        assert!(pair("0,0,45").is_err() && pair("0,0,45,nan").is_err());
    }
}
