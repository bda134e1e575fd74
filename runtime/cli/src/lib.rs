//! The `awda-run` binary's parts: the protocol session, the link, recording and replay,
//! the benchmark. The binary (`main.rs`) only parses arguments and wires them up.

pub mod bench;
pub mod input;
pub mod log;
pub mod profile;
pub mod record;
pub mod replay;
pub mod serve;
pub mod session;
pub mod tcp;
pub mod token;
