//! `facetfit eval`: evaluate one model's terms — D(h), Λ(i), Λ(o), G1(i), G1(o), G, F and the
//! RGB value f(i, o) — at one pair of directions given in degrees, as a table or (`--json`) as
//! one JSON object with the inputs echoed. It is how a user checks a value by hand.
//!
//! Owns: parsing these arguments and printing. Must not touch: the math (it calls
//! [`crate::brdf`]).

use super::args;
use crate::brdf::{ModelKind, ModelParams, STD_BECKMANN_ABOVE, Smith, Terms, Vec3};
use crate::fit::SmithForm;
use anyhow::{Context, bail};

/// Arguments of `facetfit eval`.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "Example:\n  facetfit eval --model std --sigma 0.3 --gamma 1.6 --ni 1.5 \
    --rho 0,0,0 --ks 1,1,1 --theta-i 30 --phi-i 0 --theta-o 45 --phi-o 180\n  \
    facetfit eval --model low --A 20,20,20 --B 300 --C 0.6 --ni 1.5 --theta-i 30 --theta-o 30 --phi-o 180"
)]
pub struct EvalArgs {
    /// The model: std, ggx, beckmann or low.
    #[arg(long)]
    pub model: ModelKind,
    /// Roughness σ (std, ggx, beckmann), in [0.005, 1].
    #[arg(long, allow_negative_numbers = true)]
    pub sigma: Option<f64>,
    /// STD shape γ > 1.5 (std only); `inf` means the Beckmann limit (exact Beckmann code path).
    #[arg(long, allow_negative_numbers = true)]
    pub gamma: Option<String>,
    /// Refractive index of the dielectric Fresnel term, in [1, 3] (required unless --eta and
    /// --kappa give a conductor's).
    #[arg(long, allow_negative_numbers = true, required_unless_present_any = ["eta", "kappa"])]
    pub ni: Option<f64>,
    /// Conductor Fresnel: η of the complex index η + iκ, r,g,b or one value, each in [0.05, 4]
    /// (with --kappa, instead of --ni).
    #[arg(long, allow_negative_numbers = true)]
    pub eta: Option<String>,
    /// Conductor Fresnel: κ of the complex index η + iκ, r,g,b or one value, each in [0, 10].
    #[arg(long, allow_negative_numbers = true)]
    pub kappa: Option<String>,
    /// Diffuse albedo ρ: r,g,b (or one value for all three), each in [0, 1].
    #[arg(long, default_value = "0,0,0", allow_negative_numbers = true)]
    pub rho: String,
    /// Specular factor ρs (Cook–Torrance models): r,g,b or one value, each in [0, 3].
    #[arg(long, allow_negative_numbers = true)]
    pub ks: Option<String>,
    /// Löw's lobe height A: r,g,b or one value, each in [0, 100].
    #[arg(long = "A", allow_negative_numbers = true)]
    pub a: Option<String>,
    /// Löw's B, in [0, 1e5].
    #[arg(long = "B", allow_negative_numbers = true)]
    pub b: Option<f64>,
    /// Löw's C, in [0, 2].
    #[arg(long = "C", allow_negative_numbers = true)]
    pub c: Option<f64>,
    /// Smith G of the Cook–Torrance models: separable (default) or height-correlated.
    #[arg(long, value_enum, default_value_t)]
    pub smith: SmithForm,
    /// Polar angle of the incident direction i, degrees in [0, 90).
    #[arg(long, allow_negative_numbers = true)]
    pub theta_i: f64,
    /// Azimuth of i, degrees.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub phi_i: f64,
    /// Polar angle of the outgoing direction o, degrees in [0, 90).
    #[arg(long, allow_negative_numbers = true)]
    pub theta_o: f64,
    /// Azimuth of o, degrees.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub phi_o: f64,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
}

fn direction(name: &str, theta: f64, phi: f64) -> anyhow::Result<Vec3> {
    if !(0.0..90.0).contains(&theta) {
        bail!("--theta-{name} = {theta} is outside [0, 90) degrees (the open upper hemisphere)");
    }
    if !phi.is_finite() {
        bail!("--phi-{name} = {phi} is not a finite angle");
    }
    Ok(Vec3::from_spherical_deg(theta, phi))
}

/// Build the parameter set from the arguments; model-specific flags that do not apply are
/// errors, so a typo cannot be silently ignored.
fn params(args: &EvalArgs) -> anyhow::Result<ModelParams> {
    let kind = args.model;
    let rho = args::rgb("rho", &args.rho)?;
    let ks = args.ks.as_deref().map(|s| args::rgb("ks", s)).transpose()?;
    let a = args.a.as_deref().map(|s| args::rgb("A", s)).transpose()?;
    let gamma = args.gamma.as_deref().map(args::gamma).transpose()?;
    let eta = args
        .eta
        .as_deref()
        .map(|s| args::rgb("eta", s))
        .transpose()?;
    let kappa = args
        .kappa
        .as_deref()
        .map(|s| args::rgb("kappa", s))
        .transpose()?;
    if kind == ModelKind::Low {
        if args.ks.is_some() || args.sigma.is_some() || args.gamma.is_some() {
            bail!("--model low takes --A, --B and --C instead of --ks, --sigma and --gamma");
        }
    } else {
        if args.a.is_some() || args.b.is_some() || args.c.is_some() {
            bail!("--A, --B and --C belong to --model low; --model {kind} takes --ks and --sigma");
        }
        if kind == ModelKind::Std && args.gamma.is_none() {
            bail!("--model std needs --gamma (γ > 1.5, or 'inf' for the Beckmann limit)");
        }
    }
    let gamma = gamma.flatten();
    Ok(ModelParams {
        model: kind,
        rho,
        ks,
        a,
        ni: args.ni,
        eta,
        kappa,
        sigma: args.sigma,
        gamma,
        b: args.b,
        c: args.c,
    })
}

/// Run `facetfit eval`.
pub fn run(args: EvalArgs) -> anyhow::Result<()> {
    let out = evaluate(&args)?;
    println!("{out}");
    Ok(())
}

/// Evaluate and format (table or JSON), separated from printing for tests.
pub fn evaluate(args: &EvalArgs) -> anyhow::Result<String> {
    let smith: Smith = args.smith.into();
    // no −0.0 in the output: neither in the echoed inputs nor in the terms
    let p = params(args)?.without_negative_zeros();
    let model = p.to_model_with(smith).context("invalid model parameters")?;
    let warning = p.check_user_range().err();
    let i = direction("i", args.theta_i, args.phi_i)?;
    let o = direction("o", args.theta_o, args.phi_o)?;
    let Some(t) = model.eval_terms(i, o).map(positive_zeros) else {
        bail!("a direction is at or below the horizon");
    };
    let finite = t.f.iter().all(|v| v.is_finite())
        && [t.d, t.lambda_i, t.lambda_o, t.g1_i, t.g1_o, t.s]
            .iter()
            .flatten()
            .all(|v| v.is_finite());
    if !finite {
        bail!("the evaluation produced a non-finite value (please report this as a bug)");
    }
    if let Some(w) = &warning {
        let how = match p.gamma {
            Some(g) if g > STD_BECKMANN_ABOVE => {
                "by the Beckmann path (γ above 1e7, docs/std-math.md §4)"
            }
            _ => "(the model accepts any finite γ > 1.5)",
        };
        eprintln!("note: {w}; evaluated anyway {how}");
    }
    if args.json {
        Ok(json(args, &p, smith, i, o, &t)?)
    } else {
        Ok(table(args, &p, smith, &t))
    }
}

/// x + 0.0: −0.0 becomes +0.0, every other value (NaN included) stays.
fn pz(x: f64) -> f64 {
    x + 0.0
}

fn pz3(v: Vec3) -> Vec3 {
    Vec3::new(pz(v.x), pz(v.y), pz(v.z))
}

/// The terms with every −0.0 made +0.0.
fn positive_zeros(t: Terms) -> Terms {
    Terms {
        h: pz3(t.h),
        d: t.d.map(pz),
        lambda_i: t.lambda_i.map(pz),
        lambda_o: t.lambda_o.map(pz),
        g1_i: t.g1_i.map(pz),
        g1_o: t.g1_o.map(pz),
        s: t.s.map(pz),
        g: pz(t.g),
        f_fresnel: t.f_fresnel.map(pz),
        f: t.f.map(pz),
    }
}

fn json(
    args: &EvalArgs,
    p: &ModelParams,
    smith: Smith,
    i: Vec3,
    o: Vec3,
    t: &Terms,
) -> anyhow::Result<String> {
    let v3 = |v: Vec3| [pz(v.x), pz(v.y), pz(v.z)];
    let mut obj = serde_json::json!({
        "model": p.model.name(),
        "params": p,
        "smith": match smith { Smith::Separable => "separable", Smith::HeightCorrelated => "correlated" },
        "theta_i": pz(args.theta_i),
        "phi_i": pz(args.phi_i),
        "theta_o": pz(args.theta_o),
        "phi_o": pz(args.phi_o),
        "i": v3(i),
        "o": v3(o),
        "h": v3(t.h),
        "D": t.d,
        "lambda_i": t.lambda_i,
        "lambda_o": t.lambda_o,
        "G1_i": t.g1_i,
        "G1_o": t.g1_o,
        "G": t.g,
        // one number for a dielectric (the same in every channel), r, g, b for a conductor
        "F": if t.f_fresnel.iter().all(|f| *f == t.f_fresnel[0]) {
            serde_json::json!(t.f_fresnel[0])
        } else {
            serde_json::json!(t.f_fresnel)
        },
        "f": t.f,
    });
    if let (Some(s), Some(map)) = (t.s, obj.as_object_mut()) {
        map.insert("S".to_string(), serde_json::json!(s));
    }
    Ok(serde_json::to_string_pretty(&obj)?)
}

fn table(args: &EvalArgs, p: &ModelParams, smith: Smith, t: &Terms) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let desc = match p.model {
        ModelKind::Low => format!(
            "low  A = {:?}  B = {}  C = {}  {}  rho = {:?}",
            p.a.unwrap_or_default(),
            p.b.unwrap_or_default(),
            p.c.unwrap_or_default(),
            p.fresnel_text(),
            p.rho
        ),
        k => format!(
            "{k}  sigma = {}  gamma = {}  {}  rho = {:?}  ks = {:?}  smith = {}",
            p.sigma.unwrap_or_default(),
            match (k, p.gamma) {
                (ModelKind::Ggx, _) => "2".to_string(),
                (_, Some(g)) => crate::brdf::display_number(&g),
                (_, None) => "inf (Beckmann)".to_string(),
            },
            p.fresnel_text(),
            p.rho,
            p.ks.unwrap_or_default(),
            match smith {
                Smith::Separable => "separable",
                Smith::HeightCorrelated => "correlated",
            }
        ),
    };
    let _ = writeln!(s, "model  {desc}");
    let _ = writeln!(
        s,
        "i      theta = {}°  phi = {}°\no      theta = {}°  phi = {}°",
        pz(args.theta_i),
        pz(args.phi_i),
        pz(args.theta_o),
        pz(args.phi_o)
    );
    let _ = writeln!(s, "h      ({:.6}, {:.6}, {:.6})", t.h.x, t.h.y, t.h.z);
    let row = |s: &mut String, k: &str, v: Option<f64>| {
        if let Some(v) = v {
            let _ = writeln!(s, "{k:<10} {v:.12e}");
        }
    };
    row(&mut s, "D(h)", t.d);
    row(&mut s, "S(h)", t.s);
    row(&mut s, "Λ(i)", t.lambda_i);
    row(&mut s, "Λ(o)", t.lambda_o);
    row(&mut s, "G1(i)", t.g1_i);
    row(&mut s, "G1(o)", t.g1_o);
    row(&mut s, "G", Some(t.g));
    if t.f_fresnel.iter().all(|f| *f == t.f_fresnel[0]) {
        row(&mut s, "F", Some(t.f_fresnel[0]));
    } else {
        let f = t.f_fresnel;
        let _ = writeln!(s, "{:<10} {:.12e}  {:.12e}  {:.12e}", "F", f[0], f[1], f[2]);
    }
    let _ = write!(
        s,
        "f (sr⁻¹)   {:.12e}  {:.12e}  {:.12e}",
        t.f[0], t.f[1], t.f[2]
    );
    s
}
