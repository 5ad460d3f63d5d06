//! The `chufa` command: [`chufa::App`] with no plugins. A researcher's own binary is the same
//! two lines with `.add_effect(...)` (see `examples/van-der-waals-effect`).

fn main() -> std::process::ExitCode {
    chufa::App::new().run()
}
