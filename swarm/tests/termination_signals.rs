//! A termination request survives the signals that follow it. The supervisor asks a
//! process to leave with SIGTERM, then SIGCONT (so that a paused one can leave);
//! iceoryx2's handler keeps only the last signal it caught, so a SIGCONT handled after
//! the SIGTERM used to erase the request, and the process ran on until it was killed
//! after the grace.
//!
//! One test in its own binary: the signals are real and reach this whole process.

use swarm::channel::{handle_termination_signals, termination_requested};

fn raise(signal: libc::c_int) {
    // SAFETY: raise on this thread; the handler is installed (or the signal ignored
    // by default, SIGCONT) before any call.
    assert_eq!(unsafe { libc::raise(signal) }, 0);
}

#[test]
fn a_sigterm_followed_by_a_sigcont_is_still_a_termination() {
    handle_termination_signals();
    raise(libc::SIGCONT);
    assert!(
        !termination_requested(),
        "a SIGCONT alone is no request to leave"
    );
    // iceoryx2's handler is still called after ours: its WaitSets see the request.
    raise(libc::SIGTERM);
    assert!(iceoryx2_bb_posix::signal::SignalHandler::termination_requested());
    // raise returns once the handler ran: the SIGCONT is caught after the SIGTERM.
    raise(libc::SIGTERM);
    raise(libc::SIGCONT);
    assert!(termination_requested());
    // And it stays one for every later reader.
    assert!(termination_requested());
}
