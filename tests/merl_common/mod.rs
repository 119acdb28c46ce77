//! What the merl tests share: the NBRDF networks that ship in `data/nbrdf/`.

use std::path::PathBuf;

/// The NBRDF networks that ship with the crate.
const NBRDF_DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/data/nbrdf");

/// A network of `data/nbrdf/`; a missing file is a broken checkout, not a reason to skip.
pub fn nbrdf(name: &str) -> PathBuf {
    let dir = PathBuf::from(NBRDF_DIR);
    assert!(
        dir.is_dir(),
        "{} is missing: the NBRDF networks ship with the repository (data/nbrdf/README.md)",
        dir.display()
    );
    let path = dir.join(name);
    assert!(
        path.is_file(),
        "{} is missing from data/nbrdf/",
        path.display()
    );
    path
}
