//! The text readers on bytes (the entry points the fuzzer drives) and the wide files that
//! fuzzing's per-input time limit pointed at: a duplicate-label check and the table's column
//! lookup compared every label with every other (quadratic: minutes for 10^5 columns).

use gaitlab_opensim::storage::{parse_storage, read_storage};
use gaitlab_opensim::trc::parse_trc_file;
use std::path::Path;
use std::time::Instant;

fn wide_storage(n: usize, last: &str) -> String {
    let mut labels = vec!["time".to_string()];
    labels.extend((1..n).map(|k| format!("c{k}")));
    labels.push(last.to_string());
    let row = vec!["0.5"; labels.len()].join("\t");
    format!("wide\nendheader\n{}\n{row}\n", labels.join("\t"))
}

#[test]
fn a_storage_file_of_100000_columns_reads_in_linear_time() {
    let n = 100_000;
    let t0 = Instant::now();
    let st = parse_storage(Path::new("wide.sto"), wide_storage(n, "last").as_bytes()).unwrap();
    let dt = t0.elapsed().as_secs_f64();
    assert_eq!(st.table.n_cols(), n + 1);
    assert_eq!(st.table.get("last"), Some(&[0.5][..]));
    assert!(dt < 1.0, "{dt} s");
    // the duplicate is still found, with the same one-line message
    let e = parse_storage(Path::new("dup.sto"), wide_storage(n, "c7").as_bytes()).unwrap_err();
    assert_eq!(e.to_string(), "dup.sto:3: column label 'c7' appears twice");
}

#[test]
fn the_bytes_reader_names_the_file_like_the_path_reader() {
    let dir = std::env::temp_dir().join(format!("gaitlab-text-fuzz-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("bad.mot");
    let text = "name\nnRows=2\nendheader\ntime\tq\n0\t1\n";
    std::fs::write(&p, text).unwrap();
    let from_path = read_storage(&p).unwrap_err().to_string();
    assert_eq!(from_path, parse_storage(&p, text.as_bytes()).unwrap_err().to_string());
    assert!(
        from_path.contains("bad.mot") && from_path.contains("nRows=2"),
        "{from_path}"
    );
    let e = parse_trc_file(Path::new("x.trc"), b"PathFileType 4 (X/Y/Z) x.trc\n").unwrap_err();
    assert_eq!(e.to_string(), "x.trc: only 2 lines; a TRC file has 5 header lines");
}
