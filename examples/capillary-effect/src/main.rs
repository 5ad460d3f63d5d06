//! `chufa-capillary`: the chufa command with the capillary effect added.

fn main() -> std::process::ExitCode {
    chufa::App::new()
        .add_effect(chufa_capillary::CapillaryEffect)
        .run()
}
