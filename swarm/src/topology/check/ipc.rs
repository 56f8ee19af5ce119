//! `[ipc]`: the wake strategy and its spin budget.

use super::units::show;
use super::Checker;
use crate::topology::model::*;
use crate::topology::raw::*;

/// The longest spin budget of `spin-then-wait`: a longer one is a `spin`.
pub const MAX_SPIN_BUDGET_S: f64 = 1.0;

impl Checker<'_> {
    pub(super) fn ipc(&mut self, t: &S<RawIpc>) -> Option<Ipc> {
        let r = t.get_ref();
        let kind = match &r.wake {
            None => Some(WakeKind::Waitset),
            Some(w) => self.keyword(w, "wake strategy", WakeKind::NAMES),
        };
        let measure = r.measure.as_ref().is_none_or(|m| *m.get_ref());
        let wake = match (kind?, &r.spin_budget_us) {
            (WakeKind::SpinThenWait, None) => WakeStrategy::SpinThenWait {
                budget_s: DEFAULT_SPIN_BUDGET_S,
            },
            (WakeKind::SpinThenWait, Some(b)) => {
                let us = *b.get_ref();
                let max_us = MAX_SPIN_BUDGET_S * 1e6;
                if !(us.is_finite() && us > 0.0 && us <= max_us) {
                    let got = self.got(&b.span(), "us");
                    self.err(
                        &b.span(),
                        format!(
                            "ipc.spin_budget_us must be above 0 and at most {} us (1 s), got {got}",
                            show(max_us)
                        ),
                    );
                    return None;
                }
                WakeStrategy::SpinThenWait { budget_s: us / 1e6 }
            }
            (kind, Some(b)) => {
                // Said once: whatever the budget's value, it has no strategy to go with.
                let what = if kind == WakeKind::Spin {
                    "polls until a message comes"
                } else {
                    "(the default) never spins"
                };
                self.err(
                    &b.span(),
                    format!(
                        "ipc.spin_budget_us applies only to wake = \"{}\"; wake = \"{}\" {what}",
                        WakeKind::SpinThenWait.name(),
                        kind.name()
                    ),
                );
                return None;
            }
            (WakeKind::Spin, None) => WakeStrategy::Spin,
            (WakeKind::Waitset, None) => WakeStrategy::Waitset,
        };
        Some(Ipc { wake, measure })
    }
}
