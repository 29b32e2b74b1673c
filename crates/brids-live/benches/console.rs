//! Criterion benchmarks of the operator console (figures in docs/LIVE.md, "Operator
//! console"): what showing one control period's view costs the host loop.
//!
//! - `tui_show_100x33`: `TuiConsole::show` of the sample view (two robots, arena_v1's
//!   walls and zones) on a 100 × 33 `TestBackend`: layout, map and panes drawn, the
//!   frame diffed against the last.
//! - `plain_show_changed`: `PlainConsole::show` printing a status line (every period
//!   on) to a sink.
//! - `plain_show_unchanged`: the usual case, nothing worth a line changed.

use brids_env::Arena;
use brids_live::operator::{Console, KeySource, PlainConsole, TuiConsole, sample};
use criterion::{Criterion, black_box, criterion_group, criterion_main};
use ratatui::backend::TestBackend;
use ratatui::crossterm::event::Event;
use std::time::Duration;

struct NoKeys;

impl KeySource for NoKeys {
    fn next(&mut self, _: Duration) -> std::io::Result<Option<Event>> {
        Ok(None)
    }
}

fn benches(c: &mut Criterion) {
    let mut view = sample::view();
    let mut tui =
        TuiConsole::with_backend(TestBackend::new(100, 33), NoKeys, Some(Arena::v1())).unwrap();
    c.bench_function("tui_show_100x33", |b| {
        b.iter(|| {
            // A new time each period, as in the host loop, so the title changes.
            view.t_s += 0.1;
            tui.show(black_box(&view)).unwrap();
        })
    });
    let input = std::io::Cursor::new(Vec::new());
    let mut every = PlainConsole::new(input, std::io::sink())
        .unwrap()
        .every_period(true);
    c.bench_function("plain_show_changed", |b| {
        b.iter(|| every.show(black_box(&view)).unwrap())
    });
    let input = std::io::Cursor::new(Vec::new());
    let mut quiet = PlainConsole::new(input, std::io::sink()).unwrap();
    c.bench_function("plain_show_unchanged", |b| {
        b.iter(|| quiet.show(black_box(&view)).unwrap())
    });
}

criterion_group!(console, benches);
criterion_main!(console);
