//! What the recorder got of each channel, and what it knows it missed: a publisher
//! counts its messages on a channel (`Header::count`, 1 for its first), so a gap
//! after the first message seen is a loss and a step back is a new publisher life
//! (a restarted process).

use std::collections::{BTreeMap, HashMap};
use swarm::report::ChannelTally;

/// Every channel's tally in one segment.
#[derive(Debug, Default)]
pub struct Tally {
    channels: BTreeMap<String, ChannelTally>,
    /// The last count seen per (channel, sender).
    last: HashMap<(String, u32), u32>,
}

impl Tally {
    /// Counts one message of `sender` on `channel` with the publisher's `count`.
    /// Returns whether it is new (a message seen already, the history a late
    /// subscriber is handed, is not counted twice nor written again).
    pub fn saw(&mut self, channel: &str, sender: u32, count: u32) -> bool {
        let key = (channel.to_string(), sender);
        let t = self.channels.entry(channel.to_string()).or_default();
        match self.last.get(&key).copied() {
            Some(prev) if count == prev => return false,
            Some(prev) if count > prev => t.lost += u64::from(count - prev - 1),
            // First message of this publisher, or of a new life of it.
            _ => {}
        }
        self.last.insert(key, count);
        t.messages += 1;
        true
    }

    pub fn channels(&self) -> &BTreeMap<String, ChannelTally> {
        &self.channels
    }

    pub fn messages(&self) -> u64 {
        self.channels.values().map(|c| c.messages).sum()
    }

    pub fn lost(&self) -> u64 {
        self.channels.values().map(|c| c.lost).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaps_are_losses_repeats_are_not_messages_and_a_step_back_is_a_new_life() {
        let mut t = Tally::default();
        assert!(t.saw("robot/1/pose", 1, 5));
        assert!(t.saw("robot/1/pose", 1, 6));
        assert!(!t.saw("robot/1/pose", 1, 6));
        assert!(t.saw("robot/1/pose", 1, 9));
        // The agent restarted: its counter starts again.
        assert!(t.saw("robot/1/pose", 1, 1));
        assert!(t.saw("robot/1/pose", 1, 2));
        // Another publisher on the same channel counts on its own.
        assert!(t.saw("robot/1/pose", 7, 3));
        let c = t.channels()["robot/1/pose"];
        assert_eq!((c.messages, c.lost), (6, 2));
        assert_eq!((t.messages(), t.lost()), (6, 2));
    }
}
