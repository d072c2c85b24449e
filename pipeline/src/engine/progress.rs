//! Progress: indicatif bars on a terminal, plain log lines otherwise.

use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use std::collections::HashMap;
use std::sync::Mutex;
use std::time::Duration;

use super::stage::NodeId;

pub struct Progress {
    quiet: bool,
    bars: Option<(MultiProgress, ProgressBar, Mutex<HashMap<NodeId, ProgressBar>>)>,
}

impl Progress {
    pub fn new(total: usize, bars: bool, quiet: bool) -> Self {
        let bars = (bars && !quiet).then(|| {
            let mp = MultiProgress::new();
            let main = mp.add(ProgressBar::new(total as u64));
            main.set_style(
                ProgressStyle::with_template("{bar:30.cyan/blue} {pos}/{len} nodes {elapsed_precise} {msg}")
                    .expect("template"),
            );
            (mp, main, Mutex::new(HashMap::new()))
        });
        Progress { quiet, bars }
    }

    fn line(&self, s: String) {
        if self.quiet {
            return;
        }
        match &self.bars {
            Some((mp, ..)) => {
                let _ = mp.println(s);
            }
            None => eprintln!("{s}"),
        }
    }

    fn tick(&self) {
        if let Some((_, main, _)) = &self.bars {
            main.inc(1);
        }
    }

    pub fn fresh(&self, node: &NodeId) {
        self.tick();
        if self.bars.is_none() && !self.quiet {
            eprintln!("[{node}] fresh");
        }
    }

    pub fn started(&self, node: &NodeId) {
        match &self.bars {
            Some((mp, _, running)) => {
                let sp = mp.add(ProgressBar::new_spinner());
                sp.set_style(ProgressStyle::with_template("  {spinner} {msg} {elapsed}").expect("template"));
                sp.set_message(node.to_string());
                sp.enable_steady_tick(Duration::from_millis(120));
                running.lock().unwrap().insert(node.clone(), sp);
            }
            None => self.line(format!("[{node}] running")),
        }
    }

    fn stop(&self, node: &NodeId) {
        if let Some((mp, _, running)) = &self.bars {
            if let Some(sp) = running.lock().unwrap().remove(node) {
                sp.finish_and_clear();
                mp.remove(&sp);
            }
        }
    }

    pub fn finished(&self, node: &NodeId, wall_s: f64) {
        self.stop(node);
        self.tick();
        self.line(format!("[{node}] done in {wall_s:.2} s"));
    }

    pub fn failed(&self, node: &NodeId, e: &str) {
        self.stop(node);
        self.tick();
        // failures are printed even in quiet mode
        match &self.bars {
            Some((mp, ..)) => {
                let _ = mp.println(format!("[{node}] FAILED: {e}"));
            }
            None => eprintln!("[{node}] FAILED: {e}"),
        }
    }

    pub fn skipped(&self, node: &NodeId, why: &str) {
        self.tick();
        self.line(format!("[{node}] skipped: {why}"));
    }

    pub fn finish(&self) {
        if let Some((_, main, _)) = &self.bars {
            main.finish_and_clear();
        }
    }
}
