//! What several subjects share: one lab (one learned g_v) of the defaults read out at the
//! trial's last step (`end`; the default preset reads the cycle mean), and labs derived
//! from it that reuse its g_v.

use rhi::experiment::{ExperimentConfig, Lab, Readout};
use std::path::PathBuf;
use std::process::{Command, Output};
use std::sync::OnceLock;

/// The `rhi` command run with `args`, its output.
pub fn rhi(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_rhi"))
        .args(args)
        .output()
        .unwrap()
}

/// An empty folder `name` under the test binary's temporary folder.
pub fn folder(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("all-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The defaults with the `end` read-out (SPEC.md §4's drift of a trial).
pub fn end_config() -> ExperimentConfig {
    let mut config = ExperimentConfig::default();
    config.trial.readout = Readout::End;
    config
}

/// The lab of [`end_config`], built once for the whole test binary.
pub fn end_lab() -> &'static Lab {
    static LAB: OnceLock<Lab> = OnceLock::new();
    LAB.get_or_init(|| Lab::new(end_config()).expect("default lab"))
}

/// [`end_config`] edited by `edit`, with [`end_lab`]'s g_v (the configuration validated).
pub fn end_lab_with(edit: impl FnOnce(&mut ExperimentConfig)) -> Lab {
    let mut config = end_config();
    edit(&mut config);
    Lab::with_gv(config, end_lab().gv().clone()).expect("valid configuration")
}
