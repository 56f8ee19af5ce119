//! The control channel of a running supervisor: a Unix stream socket,
//! `<run>/control.sock`, one JSON request line and one JSON answer per connection.
//! `supervisor status|kill|restart|stop|start|shutdown|latency` are its clients;
//! they find the run by `--run DIR`, or as the one live run on the machine.
//!
//! How it fits together: [`protocol`] is what goes on the wire (and the `status`
//! table a client prints); [`socket`] carries it without ever blocking the
//! supervisor's loop; [`verbs`] answers each request, acting on the supervisor
//! through the narrow [`verbs::Supervised`] interface, so that every answer text is
//! tested without processes.

pub mod protocol;
pub mod socket;
pub mod verbs;

pub use protocol::{table, Request, Row};
pub use socket::{find_run, request, Server, SOCKET};
