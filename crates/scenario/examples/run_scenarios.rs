//! Runs every scenario (or the one named) at full length and prints the
//! summaries: `run_scenarios [NAME|all] [full|short] [estimate] [duration=SECONDS]`
//! (`short`: the tests' length; `estimate`: `--estimate-base`;
//! `duration`: how long `stand` stands before its push).
fn main() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots");
    let mut options = strata_scenario::ScenarioOptions::new(root);
    options.output_dir = Some(std::env::temp_dir().join("strata-scenarios"));
    for arg in std::env::args().skip(2) {
        match arg.as_str() {
            "full" => options.length = strata_scenario::Length::Full,
            "short" => options.length = strata_scenario::Length::Short,
            "estimate" => options.estimate_base = true,
            other => match other.strip_prefix("duration=").map(str::parse) {
                Some(Ok(seconds)) => options.stand_duration = Some(seconds),
                _ => {
                    eprintln!("unknown argument {other}");
                    std::process::exit(2);
                }
            },
        }
    }
    let only = std::env::args().nth(1);
    for name in strata_scenario::list() {
        if only.as_deref().is_some_and(|o| o != "all" && o != *name) {
            continue;
        }
        match strata_scenario::run(name, &options) {
            Ok(s) => println!("{s}"),
            Err(e) => println!("{name}: error {e}"),
        }
    }
}
