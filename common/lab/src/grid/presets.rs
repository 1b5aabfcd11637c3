//! The grid rows of experiments.md as named presets.
//!
//! # Choices where experiments.md is silent
//!
//! - Multi-treatment rows are one experiment whose run covers every treatment (a grid of
//!   `--set` values, see [`super::GridExperiment`]); `--set KEY=V` on a treatment key runs only
//!   that treatment. T-tests compare the values of the row's compared key (random against
//!   roulette, gradient off against on, N against the next N, ...) with everything else fixed.
//! - `zcs-woods1e-t3-a/-b` keep the rest of `zcs-woods1e-t2` (N=800, tau=0.2): type3 is
//!   type2 with the continuous payoff. `zcs-woods1em-t1` keeps the `zcs-woods1e-t1`
//!   parameters (key-door's with beta=0.85, gamma=0.05): woods1em-type1 is type1 with a
//!   third goal.
//! - Lengths (every one is the `trials` key): ZCS 2000 on-line trials + 20% deterministic
//!   (sweeps: 1000 + 20%). XCS exploit trials (as many explore trials between them): 15000
//!   for the N studies and the specificity study (as experiments.md says); for the simpler
//!   problems 2000 (woods1, key-door, carry-flag, woods1e types; a 5x5 torus with one or two
//!   goals two steps away at most), 5000 (woods1em types, maze5: longer chains, three goals)
//!   and 10000 (maze5em, the largest).
//! - Sweep grids: ZCS beta in {0.2, 0.5, 0.8, 0.95} x gamma in {0.05, 0.2, 0.5, 0.71} on
//!   woods1e-type1 (the zcs-woods1e-t1 preset otherwise) and N in {400, 800, 1600} x mu in
//!   {0.001, 0.002, 0.01, 0.04} on the same; XCS beta in {0.05, 0.1, 0.2, 0.4} x gamma in
//!   {0.5, 0.71, 0.9} on woods1e-type1 at the default N=1600.
//! - `xcs-no-offspring-penalty` runs both arms (`offspring_fitness_factor` 1 = reduction off
//!   and 0.1 = on) so its t-test per N is self-contained; random explore.
//! - `xcs-specificity` runs maze5em at N=6400, P#=0.33, random and roulette explore.
//! - `zcs-woods1e-t3-search` is the study's search for a type-3 parameter set optimal in both
//!   steps and reward (section 2.10, thesis.txt line 756: "approximately 1250 unique sets of
//!   parameter settings"), at a scale that fits one machine: 120 sets of beta x gamma over the
//!   regions the study searched (beta up to 0.99, gamma 0.05-0.9), including its two reported
//!   sets (0.975, 0.775) and (0.98, 0.425), each at zcs-woods1e-t3-a's length (2000 + 20%
//!   trials, 10 runs). The full-scale search is a sharded `lab sweep` (docs/cluster.md).

use gridworld::ProblemKind;

use super::settings::Settings;
use super::{Compare, GridExperiment};
use crate::experiment::LabError;
use crate::sweep::Axis;

fn axis(key: &str, values: &[&str]) -> Axis {
    Axis { key: key.into(), values: values.iter().map(|v| v.to_string()).collect() }
}

fn n_range() -> Vec<String> {
    (1..=15).map(|i| (200 * i).to_string()).collect()
}

/// ZCS settings with the given lcs parameters.
fn zcs(problem: ProblemKind, params: &[(&str, &str)]) -> Result<Settings, LabError> {
    params.iter().try_fold(Settings::zcs(problem), |s, (k, v)| s.with(k, v))
}

fn xcs(problem: ProblemKind, params: &[(&str, &str)]) -> Result<Settings, LabError> {
    params.iter().try_fold(Settings::xcs(problem), |s, (k, v)| s.with(k, v))
}

const KEY_DOOR: &[(&str, &str)] = &[
    ("n", "800"),
    ("p_hash", "0.33"),
    ("s0", "20"),
    ("beta", "0.97"),
    ("gamma", "0.17"),
    ("tau", "0.2"),
    ("chi", "0.5"),
    ("mu", "0.002"),
    ("rho", "0.25"),
    ("phi", "0.5"),
];

fn with(
    base: &[(&'static str, &'static str)],
    extra: &[(&'static str, &'static str)],
) -> Vec<(&'static str, &'static str)> {
    base.iter().chain(extra).copied().collect()
}

/// Every grid experiment, in the order of experiments.md.
pub fn all() -> Result<Vec<GridExperiment>, LabError> {
    use ProblemKind::*;
    let single =
        |name: &str, describe: &str, s: Settings| GridExperiment::new(name, describe, s, vec![], Compare::None);
    let multi = |name: &str, describe: &str, s: Settings, axes: Vec<Axis>, c: Compare| {
        GridExperiment::new(name, describe, s, axes, c)
    };
    let woods1e_t1 = with(KEY_DOOR, &[("beta", "0.85"), ("gamma", "0.05")]);
    let woods1e_t2: &[(&str, &str)] = &[("n", "800"), ("beta", "0.85"), ("gamma", "0.05"), ("tau", "0.2")];
    let explore = || axis("explore", &["random", "roulette"]);
    let mut v = vec![
        single("zcs-woods1-wilson", "ZCS on woods1, Wilson 1994 defaults", zcs(Woods1, &[])?),
        single(
            "zcs-woods1-bull",
            "ZCS on woods1, beta=0.8, gamma=0.02, rest Wilson",
            zcs(Woods1, &[("beta", "0.8"), ("gamma", "0.02")])?,
        ),
        single("zcs-key-door", "ZCS on key-door, N=800, beta=0.97, gamma=0.17, tau=0.2", zcs(KeyDoor, KEY_DOOR)?),
        single(
            "zcs-carry-flag",
            "ZCS on carry-flag, as key-door but beta=0.985, gamma=0.2",
            zcs(CarryFlag, &with(KEY_DOOR, &[("beta", "0.985"), ("gamma", "0.2")]))?,
        ),
        single(
            "zcs-woods1e-t1",
            "ZCS on woods1e-type1, as key-door but beta=0.85, gamma=0.05",
            zcs(Woods1eType1, &woods1e_t1)?,
        ),
        single(
            "zcs-woods1e-t2",
            "ZCS on woods1e-type2, N=800, beta=0.85, gamma=0.05, tau=0.2",
            zcs(Woods1eType2, woods1e_t2)?,
        ),
        single(
            "zcs-woods1e-t2-chargefirst",
            "ZCS on woods1e-type2 with the cost charged before the reward, as zcs-woods1e-t2",
            zcs(Woods1eType2, woods1e_t2)?.with("charge_order", "before")?,
        ),
        single(
            "zcs-woods1e-t3-a",
            "ZCS on woods1e-type3, beta=0.975, gamma=0.775 (rest as zcs-woods1e-t2)",
            zcs(Woods1eType3, &with(woods1e_t2, &[("beta", "0.975"), ("gamma", "0.775")]))?,
        ),
        single(
            "zcs-woods1e-t3-b",
            "ZCS on woods1e-type3, beta=0.98, gamma=0.425 (rest as zcs-woods1e-t2)",
            zcs(Woods1eType3, &with(woods1e_t2, &[("beta", "0.98"), ("gamma", "0.425")]))?,
        ),
        multi(
            "zcs-woods1em-t1",
            "ZCS on woods1em-type1, N in {800, 1600, 3200} (rest as zcs-woods1e-t1)",
            zcs(Woods1emType1, &woods1e_t1)?,
            vec![axis("n", &["800", "1600", "3200"])],
            Compare::Adjacent("n".into()),
        ),
        multi(
            "zcs-woods1e-t3-search",
            "ZCS on woods1e-type3, beta x gamma search (12 x 10 sets around the study's two; rest as zcs-woods1e-t2)",
            zcs(Woods1eType3, woods1e_t2)?,
            vec![
                axis(
                    "beta",
                    &["0.5", "0.7", "0.8", "0.85", "0.9", "0.925", "0.95", "0.96", "0.97", "0.975", "0.98", "0.99"],
                ),
                axis("gamma", &["0.05", "0.1", "0.2", "0.3", "0.425", "0.5", "0.6", "0.7", "0.775", "0.9"]),
            ],
            Compare::None,
        ),
        multi(
            "zcs-sweep-beta-gamma",
            "ZCS on woods1e-type1 (zcs-woods1e-t1 preset), beta x gamma grid, 1000 + 20% trials",
            zcs(Woods1eType1, &woods1e_t1)?.with("trials", "1000")?,
            vec![axis("beta", &["0.2", "0.5", "0.8", "0.95"]), axis("gamma", &["0.05", "0.2", "0.5", "0.71"])],
            Compare::None,
        ),
        multi(
            "zcs-sweep-n-mu",
            "ZCS on woods1e-type1 (zcs-woods1e-t1 preset), N x mu grid, 1000 + 20% trials",
            zcs(Woods1eType1, &woods1e_t1)?.with("trials", "1000")?,
            vec![axis("n", &["400", "800", "1600"]), axis("mu", &["0.001", "0.002", "0.01", "0.04"])],
            Compare::None,
        ),
        single(
            "xcs-woods1",
            "XCS on woods1, N=800, random explore, 2000 exploit trials",
            xcs(Woods1, &[("n", "800")])?,
        ),
        multi(
            "xcs-maze5",
            "XCS on maze5, N in {1000, 2000}, random explore, gradient off/on, 5000 exploit trials",
            xcs(Maze5, &[])?.with("trials", "5000")?,
            vec![axis("n", &["1000", "2000"]), axis("gradient", &["false", "true"])],
            Compare::Pairs("gradient".into()),
        ),
    ];
    for (name, kind, what) in [
        ("xcs-key-door", KeyDoor, "key-door"),
        ("xcs-carry-flag", CarryFlag, "carry-flag"),
        ("xcs-woods1e-t1", Woods1eType1, "woods1e-type1"),
        ("xcs-woods1e-t2", Woods1eType2, "woods1e-type2"),
        ("xcs-woods1e-t3", Woods1eType3, "woods1e-type3"),
    ] {
        v.push(multi(
            name,
            &format!("XCS on {what}, N in {{1600, 3200}}, random / roulette explore, 2000 exploit trials"),
            xcs(kind, &[])?,
            vec![axis("n", &["1600", "3200"]), explore()],
            Compare::Pairs("explore".into()),
        ));
    }
    for (name, kind, what) in
        [("xcs-woods1em-t1", Woods1emType1, "woods1em-type1"), ("xcs-woods1em-t2", Woods1emType2, "woods1em-type2")]
    {
        v.push(multi(
            name,
            &format!("XCS on {what}, N in {{1600, 3200, 6400}}, random / roulette explore, 5000 exploit trials"),
            xcs(kind, &[])?.with("trials", "5000")?,
            vec![axis("n", &["1600", "3200", "6400"]), explore()],
            Compare::Pairs("explore".into()),
        ));
    }
    v.push(multi(
        "xcs-maze5em",
        "XCS on maze5em-type1, N in {6400, 8000}, P# in {0.33, 0.1}, random / roulette, 10000 exploit trials",
        xcs(Maze5emType1, &[])?.with("trials", "10000")?,
        vec![axis("n", &["6400", "8000"]), axis("p_hash", &["0.33", "0.1"]), explore()],
        Compare::Pairs("explore".into()),
    ));
    v.push(multi(
        "xcs-sweep-beta-gamma",
        "XCS on woods1e-type1, beta x gamma grid, N=1600, random explore, 2000 exploit trials",
        xcs(Woods1eType1, &[])?,
        vec![axis("beta", &["0.05", "0.1", "0.2", "0.4"]), axis("gamma", &["0.5", "0.71", "0.9"])],
        Compare::None,
    ));
    v.push(multi(
        "xcs-n-sweep",
        "XCS on woods1e-type1 and -type3, N = 200..3000 step 200, random vs roulette, 15000 exploit trials",
        xcs(Woods1eType1, &[])?.with("trials", "15000")?,
        vec![
            axis("problem", &["woods1e-type1", "woods1e-type3"]),
            Axis { key: "n".into(), values: n_range() },
            explore(),
        ],
        Compare::Pairs("explore".into()),
    ));
    v.push(multi(
        "xcs-no-offspring-penalty",
        "XCS on woods1e-type1, N = 200..3000 step 200, offspring fitness reduction off (factor 1) vs on (0.1), 15000 exploit trials",
        xcs(Woods1eType1, &[])?.with("trials", "15000")?,
        vec![Axis { key: "n".into(), values: n_range() }, axis("offspring_fitness_factor", &["1", "0.1"])],
        Compare::Pairs("offspring_fitness_factor".into()),
    ));
    v.push(multi(
        "xcs-specificity",
        "XCS on maze5em-type1, N=6400, random / roulette; mean specificity per state, 15000 exploit trials",
        xcs(Maze5emType1, &[("n", "6400")])?.with("trials", "15000")?,
        vec![explore()],
        Compare::Pairs("explore".into()),
    ));
    Ok(v)
}
