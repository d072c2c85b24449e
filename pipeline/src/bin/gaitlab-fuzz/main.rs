//! gaitlab-fuzz: coverage-guided fuzzing of the file readers (see tests/fuzz/README.md).
//!
//! * `gaitlab-fuzz TARGET` — under afl.rs (`--features fuzz-afl`, built with `cargo afl build`):
//!   one input per loop, persistent mode; a panic or an allocation over 1 GiB aborts, which
//!   afl records as a crash; afl's `-t 1000` makes an input over 1 s a hang.
//! * `gaitlab-fuzz replay TARGET FILE|DIR...` — run files (e.g. afl's queue) once each, catching
//!   panics, and print one JSON line: inputs, panics, the slowest input (s) and the largest
//!   single allocation and live peak (bytes).

mod alloc;
mod targets;

#[global_allocator]
static ALLOC: alloc::Counting = alloc::Counting;

use std::time::Instant;

fn usage() -> ! {
    eprintln!(
        "usage: gaitlab-fuzz TARGET | gaitlab-fuzz replay TARGET FILE...  (targets: {})",
        targets::TARGETS.join(", ")
    );
    std::process::exit(2)
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("replay") if args.len() >= 2 => replay(&args[1], &args[2..]),
        Some(t) if targets::TARGETS.contains(&t) => fuzz(t.to_string()),
        _ => usage(),
    }
}

#[cfg(feature = "fuzz-afl")]
fn fuzz(target: String) {
    afl::fuzz!(|data: &[u8]| {
        alloc::reset();
        targets::run(&target, data);
    });
}

#[cfg(not(feature = "fuzz-afl"))]
fn fuzz(_target: String) {
    eprintln!("gaitlab-fuzz: built without the fuzz-afl feature; only `replay` works");
    std::process::exit(2)
}

fn replay(target: &str, files: &[String]) {
    if !targets::TARGETS.contains(&target) {
        usage();
    }
    let files = expand(files);
    let (mut panics, mut slowest, mut max_one, mut max_live) = (0usize, 0f64, 0usize, 0usize);
    for f in &files {
        let data = std::fs::read(f).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        alloc::reset();
        let t0 = Instant::now();
        let ok = std::panic::catch_unwind(|| targets::run(target, &data)).is_ok();
        let dt = t0.elapsed().as_secs_f64();
        let (one, live) = alloc::stats();
        if !ok {
            panics += 1;
            eprintln!("panic: {}", f.display());
        }
        if dt > 1.0 {
            eprintln!("slow ({dt:.2} s): {}", f.display());
        }
        slowest = slowest.max(dt);
        max_one = max_one.max(one);
        max_live = max_live.max(live);
    }
    println!(
        "{{\"inputs\": {}, \"panics\": {panics}, \"slowest_s\": {slowest:.4}, \"max_single_alloc_bytes\": {max_one}, \"max_live_bytes\": {max_live}}}",
        files.len()
    );
}

/// The files named, a folder standing for the files in it (afl's `queue/`, `crashes/`).
fn expand(args: &[String]) -> Vec<std::path::PathBuf> {
    let mut out = vec![];
    for a in args {
        let p = std::path::PathBuf::from(a);
        match std::fs::read_dir(&p) {
            Ok(d) => {
                let mut v: Vec<_> = d.flatten().map(|e| e.path()).filter(|p| p.is_file()).collect();
                v.sort();
                out.extend(v);
            }
            Err(_) => out.push(p),
        }
    }
    out
}
