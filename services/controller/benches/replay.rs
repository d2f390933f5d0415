//! How fast `strata replay` runs: every recording of the regression suite
//! (`tests/recordings/*.mcap`) replayed three times; prints the cycles per
//! second of each run and the median.
//!
//! `cargo bench -p strata-controller --bench replay`

use std::path::PathBuf;
use std::time::Instant;

fn main() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let robot = root.join("robots/jvrc1");
    let mut files: Vec<PathBuf> = std::fs::read_dir(root.join("tests/recordings"))
        .expect("the recordings")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "mcap"))
        .collect();
    files.sort();
    let mut rates = Vec::new();
    for _ in 0..3 {
        for file in &files {
            let start = Instant::now();
            let report = strata_controller::replay(file, Some(&robot), "").expect("a replay");
            let rate = report.cycles as f64 / start.elapsed().as_secs_f64();
            assert!(
                report.identical,
                "{}: {:?}",
                file.display(),
                report.first_divergence
            );
            println!(
                "{:<22} {:>5} cycles  {:>8.0} cycles/s",
                file.file_name().unwrap_or_default().to_string_lossy(),
                report.cycles,
                rate
            );
            rates.push(rate);
        }
    }
    rates.sort_by(f64::total_cmp);
    println!(
        "replay: median {:.0} cycles/s over {} runs ({:.1}x real time at 1 kHz)",
        rates[rates.len() / 2],
        rates.len(),
        rates[rates.len() / 2] / 1000.0
    );
}
