//! The Zenoh bridge with real processes, in one test binary (each binary
//! that links Zenoh costs half a minute of build): what it forwards and
//! how it fails ([`forwarding`]), and what it refuses an attacker
//! ([`security`]).

mod bridging;
mod forwarding;
mod security;
