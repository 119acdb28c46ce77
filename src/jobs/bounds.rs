//! Server-side bounds on a job's options, so that one request cannot hold the fit pool for
//! days: population, generations, local-search starts and budget, and the sample set's
//! counts. The defaults admit every preset as it ships (`paper`'s 5,000 × 100, `thorough`'s
//! 16 starts of 3,000 evaluations) and the default sample set (40 × 1229); a server changes
//! them with `serve` flags.
//!
//! Owns: the bounds and the check of resolved options against them. Must not touch: what the
//! options mean to the fit.

use crate::fit::FitOptions;

/// The largest value of each bounded job option.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct JobBounds {
    /// `population`.
    pub population: u64,
    /// `generations`.
    pub generations: u64,
    /// `polish_starts`.
    pub polish_starts: u64,
    /// `polish_evals`.
    pub polish_evals: u64,
    /// `samples.n_incidence`.
    pub n_incidence: u64,
    /// `samples.n_outgoing`.
    pub n_outgoing: u64,
}

impl Default for JobBounds {
    fn default() -> Self {
        Self {
            population: 5_000,
            generations: 100,
            polish_starts: 16,
            polish_evals: 3_000,
            n_incidence: 90,
            n_outgoing: 5_000,
        }
    }
}

/// An option past its bound: which, its value and the bound.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "`{option}` = {value} is above this server's bound of {bound}; ask for at most {bound} \
     (the bounds are set by the server's operator)"
)]
pub struct OutOfBounds {
    /// The option's name as a request spells it (`samples.n_outgoing`).
    pub option: &'static str,
    /// The value asked for, after the preset's defaults were filled in.
    pub value: u64,
    /// The bound.
    pub bound: u64,
}

impl JobBounds {
    /// Check resolved options (every preset-dependent value filled in) against the bounds; the
    /// first option past its bound is the error.
    pub fn check(&self, o: &FitOptions) -> Result<(), OutOfBounds> {
        let to = |v: Option<u64>| v.unwrap_or(0);
        let checks = [
            (
                "population",
                to(o.population.map(|v| v as u64)),
                self.population,
            ),
            (
                "generations",
                to(o.generations.map(u64::from)),
                self.generations,
            ),
            (
                "polish_starts",
                to(o.polish_starts.map(|v| v as u64)),
                self.polish_starts,
            ),
            ("polish_evals", to(o.polish_evals), self.polish_evals),
            (
                "samples.n_incidence",
                o.samples.n_incidence as u64,
                self.n_incidence,
            ),
            (
                "samples.n_outgoing",
                o.samples.n_outgoing as u64,
                self.n_outgoing,
            ),
        ];
        for (option, value, bound) in checks {
            if value > bound {
                return Err(OutOfBounds {
                    option,
                    value,
                    bound,
                });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fit::Preset;

    #[test]
    fn every_shipped_preset_passes_the_default_bounds() {
        for preset in [Preset::Fast, Preset::Thorough, Preset::Paper] {
            let o = FitOptions {
                preset,
                ..FitOptions::default()
            }
            .resolved();
            assert_eq!(JobBounds::default().check(&o), Ok(()), "{preset:?}");
        }
    }

    #[test]
    fn the_first_option_past_its_bound_is_named_with_value_and_bound() {
        let o = FitOptions {
            preset: Preset::Paper,
            population: Some(100_000),
            generations: Some(10_000),
            ..FitOptions::default()
        }
        .resolved();
        let e = JobBounds::default().check(&o).unwrap_err();
        assert_eq!(
            e,
            OutOfBounds {
                option: "population",
                value: 100_000,
                bound: 5_000
            }
        );
        assert!(e.to_string().contains("`population` = 100000"));
    }
}
