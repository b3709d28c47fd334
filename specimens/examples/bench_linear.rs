//! ns per contact-step of the linear benchmark law on a shared packing (the library side of
//! `bondlab bench`, [`specimens::bench`]).
//! `cargo run --release -p specimens --example bench_linear -- PATH STEPS [THREADS]`
//! (`BONDLAB_NO_REORDER=1` keeps the file's ball order.)
use specimens::{bench::bench_packing, packing::read_packing};

fn main() -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
    let args: Vec<String> = std::env::args().collect();
    let path = args
        .get(1)
        .map(String::as_str)
        .unwrap_or("../shared/data/bench-2000.csv");
    let steps: u64 = args.get(2).map(|s| s.parse()).transpose()?.unwrap_or(2000);
    let threads: usize = args.get(3).map(|s| s.parse()).transpose()?.unwrap_or(1);
    let p = read_packing(std::path::Path::new(path), 2000.0)?;
    let reorder = std::env::var_os("BONDLAB_NO_REORDER").is_none();
    let r = bench_packing(&p, steps, threads, reorder)?;
    println!(
        "{} balls, {} threads, {} steps: {:.3} s, {:.1} us/step, {:.1} ns per active contact-step ({} active), {:.1} ns per pair-step ({} pairs), {} rebuilds",
        r.balls,
        r.threads,
        r.steps,
        r.wall,
        r.wall / r.steps as f64 * 1e6,
        r.ns_per_contact_step(),
        r.active,
        r.ns_per_pair_step(),
        r.pairs,
        r.rebuilds
    );
    Ok(())
}
