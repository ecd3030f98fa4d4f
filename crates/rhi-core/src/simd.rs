//! The CPU's vector extensions, for the loops compiled once per extension and chosen at
//! run time (`pulp`'s dispatch): the GP's prediction, the head camera's rasteriser.

use pulp::Arch;
use std::sync::OnceLock;

/// The CPU's vector extensions, detected once.
pub fn arch() -> Arch {
    static ARCH: OnceLock<Arch> = OnceLock::new();
    *ARCH.get_or_init(Arch::new)
}
