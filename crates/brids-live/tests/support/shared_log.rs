//! A live log kept in memory and shared with the test that reads it.

use std::sync::{Arc, Mutex};

/// Bytes written by the live world's log, readable by the test meanwhile.
#[derive(Clone, Default)]
pub struct SharedLog(Arc<Mutex<Vec<u8>>>);

impl std::io::Write for SharedLog {
    fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
        self.0.lock().unwrap().extend_from_slice(b);
        Ok(b.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

impl SharedLog {
    /// A live log writing here (its records readable by the test meanwhile).
    pub fn live_log(&self) -> brids_live::live_log::LiveLog {
        brids_live::live_log::LiveLog::new(
            Box::new(self.clone()) as Box<dyn std::io::Write + Send>,
            "live",
        )
    }

    /// Everything written so far.
    pub fn text(&self) -> String {
        String::from_utf8(self.0.lock().unwrap().clone()).unwrap()
    }

    /// Every line written so far, parsed as JSON (one record each).
    pub fn records(&self) -> Vec<serde_json::Value> {
        self.text()
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect()
    }
}
