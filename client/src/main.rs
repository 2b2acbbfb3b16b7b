//! `rtik-client`: the scenario driver. Its scenarios arrive with the client
//! issue; until then it says so instead of pretending.

fn main() -> std::process::ExitCode {
    eprintln!("rtik-client: no scenarios yet (they come with the client issue); see README.md");
    std::process::ExitCode::from(2)
}
