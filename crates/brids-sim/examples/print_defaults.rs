//! Prints the default simulator and beetle parameters as TOML (the source of
//! `configs/sim.toml` and `configs/beetle.toml`).
//!
//!     cargo run -p brids-sim --example print_defaults -- sim|beetle

fn main() {
    let which = std::env::args().nth(1).unwrap_or_else(|| "sim".into());
    let cfg = brids_sim::SimConfig::default();
    let text = if which == "beetle" {
        toml::to_string(&cfg.beetle)
    } else {
        #[derive(serde::Serialize)]
        struct NoBeetle<'a> {
            robot: &'a brids_sim::RobotConfig,
            timing: &'a brids_sim::TimingConfig,
            episode: &'a brids_sim::EpisodeConfig,
        }
        toml::to_string(&NoBeetle {
            robot: &cfg.robot,
            timing: &cfg.timing,
            episode: &cfg.episode,
        })
    };
    match text {
        Ok(t) => print!("{t}"),
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(1)
        }
    }
}
