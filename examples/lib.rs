//! Small programs that talk to a running `rtik-controller`, one topic each
//! (`cargo run --release -p rtik-examples --example minimal_client`):
//! `minimal_client` on the raw wire contract (shared-types and iceoryx2
//! only), `goal` through the Rust client library. The library is empty:
//! the programs are the point; `tests/tests/examples.rs` runs them.
