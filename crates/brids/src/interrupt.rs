//! Ctrl-C during a run: the first press asks the run to stop at the next episode boundary
//! (it saves what is finished and says how to resume; exit 1), the second stops the
//! process at once (exit 130). Every file is written atomically, so even the second
//! leaves no torn file; the temporary files it may leave are removed by the next resume.

use brids_lab::stop::{Press, StopSignal};
use std::sync::atomic::{AtomicUsize, Ordering};

/// Exit code of the second Ctrl-C (128 + SIGINT, as shells report a process it killed).
const ABORT_EXIT: i32 = 130;

/// Installs the handler and returns the signal it raises. Without a handler (installing
/// it failed) a Ctrl-C ends the process as the system does.
pub fn install() -> StopSignal {
    let signal = StopSignal::new();
    let raised = signal.clone();
    let presses = AtomicUsize::new(0);
    let installed =
        ctrlc::set_handler(
            move || match Press::nth(presses.fetch_add(1, Ordering::SeqCst) + 1) {
                Press::Graceful => {
                    raised.request();
                    crate::output::to_stderr(
                        "\ninterrupt: stopping at the next episode boundary \
                         (press Ctrl-C again to stop at once)",
                    );
                }
                Press::Abort => {
                    crate::output::to_stderr(
                        "\nsecond interrupt: stopping now; `brids resume` continues from the \
                         last saved replication or episode",
                    );
                    std::process::exit(ABORT_EXIT);
                }
            },
        );
    if let Err(e) = installed {
        crate::output::to_stderr(&format!("warning: Ctrl-C will stop brids at once ({e})"));
    }
    signal
}
