//! Progress bars of `facetfit fit` and `facetfit bench` on stderr, one per model: the phase (a
//! `paper` GA's generation and channel; `fast` has no fixed length, so a spinner), evaluations,
//! the best ε so far and, for the GA, an ETA. Nothing is drawn when stderr is not a terminal or
//! with `--quiet`, so `--json` on stdout and piped logs stay clean.
//!
//! Owns: drawing. Must not touch: the fit (it only reads the `Progress` reports the fit sends).

use crate::brdf::ModelKind;
use crate::fit::{FitOptions, ModelFit, Preset, Progress};
use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;

/// The bars of one material's fit: one per model, in the order asked.
pub struct FitBars {
    bars: Vec<(ModelKind, ProgressBar)>,
    /// The GA's generations per channel (`paper`), or `None` (`fast`: a spinner).
    generations: Option<u64>,
}

/// Whether bars are drawn: stderr is a terminal and `--quiet` was not given.
pub fn wanted(quiet: bool) -> bool {
    !quiet && std::io::stderr().is_terminal()
}

impl FitBars {
    /// Bars for the models of `opts` when `show`, else bars that draw nothing.
    pub fn new(opts: &FitOptions, show: bool) -> FitBars {
        let target = if show {
            ProgressDrawTarget::stderr()
        } else {
            ProgressDrawTarget::hidden()
        };
        let multi = MultiProgress::with_draw_target(target);
        let o = opts.resolved();
        let generations =
            (o.preset == Preset::Paper).then(|| u64::from(o.generations.unwrap_or(0)));
        let style = match generations {
            Some(_) => ProgressStyle::with_template(
                "{prefix:>9} [{bar:28}] generation {pos}/{len} {msg} (ETA {eta})",
            ),
            None => ProgressStyle::with_template("{prefix:>9} {spinner} {msg} ({elapsed})"),
        }
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> ");
        let bars = o
            .models
            .iter()
            .map(|&m| {
                let bar = multi.add(ProgressBar::new(generations.unwrap_or(0)));
                bar.set_style(style.clone());
                bar.set_prefix(m.name());
                bar.set_message("starting");
                if show && generations.is_none() {
                    // the spinner turns on its own thread (a hidden bar needs none)
                    bar.enable_steady_tick(std::time::Duration::from_millis(120));
                }
                (m, bar)
            })
            .collect();
        FitBars { bars, generations }
    }

    fn bar(&self, model: ModelKind) -> Option<&ProgressBar> {
        self.bars.iter().find(|(m, _)| *m == model).map(|(_, b)| b)
    }

    /// Show a progress report of the fit.
    pub fn update(&self, p: &Progress) {
        let Some(bar) = self.bar(p.model) else {
            return;
        };
        if bar.is_finished() {
            return;
        }
        let channel = ["red", "green", "blue"]
            .get(p.channel as usize)
            .unwrap_or(&"?");
        let best = if p.best_eps < f64::MAX {
            format!("{:.5e}", p.best_eps)
        } else {
            "-".into()
        };
        if let Some(g) = self.generations {
            // the red GA is the long one; green and blue (factors only) show at the end
            bar.set_position(if p.channel == 0 {
                u64::from(p.generation).min(g)
            } else {
                g
            });
        }
        bar.set_message(format!(
            "{channel}, {} evaluations, best eps {best}",
            p.evaluations
        ));
    }

    /// Close a model's bar with its result.
    pub fn finish(&self, fit: &ModelFit) {
        if let Some(bar) = self.bar(fit.params.model) {
            bar.set_style(
                ProgressStyle::with_template("{prefix:>9} {msg}")
                    .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            bar.finish_with_message(format!(
                "eps {:.5e} in {:.2} s, {} evaluations",
                fit.eps, fit.wall_s, fit.evaluations
            ));
        }
    }

    /// Remove every bar (before the results are printed).
    pub fn clear(&self) {
        for (_, bar) in &self.bars {
            bar.finish_and_clear();
        }
    }
}
