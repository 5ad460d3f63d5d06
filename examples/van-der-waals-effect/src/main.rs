//! `chufa-vdw`: the chufa command with the van der Waals effect added.

fn main() -> std::process::ExitCode {
    chufa::App::new()
        .add_effect(chufa_vdw::VanDerWaalsEffect)
        .run()
}
