//! What the recorder got of each channel, and what it knows it missed: a publisher
//! counts its messages on a channel (`Header::count`, 1 for its first), so a gap
//! after the first message seen is a loss and a step back is a new publisher life
//! (a restarted process).
//!
//! Channels are lanes numbered when the recorder starts (one per tap): counting a
//! message is an index and a short scan of its channel's publishers, no string is
//! hashed or allocated on the recorder's hot path.

use std::collections::BTreeMap;
use swarm::report::ChannelTally;

/// One channel's tally.
#[derive(Debug)]
struct Lane {
    name: String,
    /// In the report: a channel taken in but not recorded (the tick `[record]`
    /// leaves out) is counted only to know what is new.
    listed: bool,
    tally: ChannelTally,
    seen: bool,
    /// The last count seen per sender (one or two publishers per channel).
    last: Vec<(u32, u32)>,
}

/// Every channel's tally in one segment.
#[derive(Debug, Default)]
pub struct Tally {
    lanes: Vec<Lane>,
}

impl Tally {
    /// Adds channel `name` (listed in the report when `listed`); its lane number.
    pub fn lane(&mut self, name: &str, listed: bool) -> usize {
        self.lanes.push(Lane {
            name: name.to_string(),
            listed,
            tally: ChannelTally::default(),
            seen: false,
            last: Vec::new(),
        });
        self.lanes.len() - 1
    }

    /// Counts one message of `sender` on `lane` with the publisher's `count`.
    /// Returns whether it is new (a message seen already, the history a late
    /// subscriber is handed, is not counted twice nor written again).
    pub fn saw(&mut self, lane: usize, sender: u32, count: u32) -> bool {
        let Some(l) = self.lanes.get_mut(lane) else {
            return false;
        };
        l.seen = true;
        match l.last.iter_mut().find(|(s, _)| *s == sender) {
            Some((_, prev)) => {
                if count == *prev {
                    return false;
                }
                if count > *prev {
                    l.tally.lost += u64::from(count - *prev - 1);
                }
                // Else a new life of the publisher: its counter started again.
                *prev = count;
            }
            // First message of this publisher.
            None => l.last.push((sender, count)),
        }
        l.tally.messages += 1;
        true
    }

    fn listed(&self) -> impl Iterator<Item = &Lane> {
        self.lanes.iter().filter(|l| l.listed && l.seen)
    }

    /// Per listed channel that carried anything.
    pub fn channels(&self) -> BTreeMap<String, ChannelTally> {
        self.listed().map(|l| (l.name.clone(), l.tally)).collect()
    }

    pub fn messages(&self) -> u64 {
        self.listed().map(|l| l.tally.messages).sum()
    }

    pub fn lost(&self) -> u64 {
        self.listed().map(|l| l.tally.lost).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaps_are_losses_repeats_are_not_messages_and_a_step_back_is_a_new_life() {
        let mut t = Tally::default();
        let pose = t.lane("robot/1/pose", true);
        assert!(t.saw(pose, 1, 5));
        assert!(t.saw(pose, 1, 6));
        assert!(!t.saw(pose, 1, 6));
        assert!(t.saw(pose, 1, 9));
        // The agent restarted: its counter starts again.
        assert!(t.saw(pose, 1, 1));
        assert!(t.saw(pose, 1, 2));
        // Another publisher on the same channel counts on its own.
        assert!(t.saw(pose, 7, 3));
        let c = t.channels()["robot/1/pose"];
        assert_eq!((c.messages, c.lost), (6, 2));
        assert_eq!((t.messages(), t.lost()), (6, 2));
    }

    #[test]
    fn a_channel_not_listed_is_told_apart_but_not_reported() {
        let mut t = Tally::default();
        let tick = t.lane("clock/tick", false);
        let pose = t.lane("robot/1/pose", true);
        let quiet = t.lane("robot/2/pose", true);
        assert!(t.saw(tick, 0, 1));
        assert!(!t.saw(tick, 0, 1));
        assert!(t.saw(tick, 0, 3));
        assert!(t.saw(pose, 1, 1));
        assert_eq!(t.channels().keys().collect::<Vec<_>>(), ["robot/1/pose"]);
        assert_eq!((t.messages(), t.lost()), (1, 0));
        assert!(!t.saw(quiet + 1, 1, 1), "no such lane");
    }
}
