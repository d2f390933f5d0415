//! Runs every scenario (or the one named) at full length and prints the summaries.
fn main() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots");
    let mut options = strata_scenario::ScenarioOptions::new(root);
    options.output_dir = Some(std::env::temp_dir().join("strata-scenarios"));
    if std::env::args().nth(2).as_deref() == Some("short") {
        options.length = strata_scenario::Length::Short;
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
