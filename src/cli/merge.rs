//! `lancer merge`: read the part files, join them (`render::merge`), write the image
//! atomically and say what was missing.

use std::path::{Path, PathBuf};

use lancer::{Error, film};
use rayon::prelude::*;

use super::args::MergeArgs;
use super::refuse_overwrite;

pub fn run(args: MergeArgs) -> Result<(), Error> {
    film::check_output_path(&args.output)?;
    let parts: Vec<&Path> = args.parts.iter().map(PathBuf::as_path).collect();
    refuse_overwrite(&args.output, &parts, "merge never overwrites a part")?;
    let parts = args
        .parts
        .par_iter()
        .map(|path| film::part::read_part(path).map(|part| (path.clone(), part)))
        .collect::<Result<Vec<_>, Error>>()?;
    let merged = lancer::render::merge::merge(&parts, args.allow_missing).map_err(|e| match e {
        Error::Parts(m) if m.contains("missing") => Error::Parts(format!(
            "{m} (--allow-missing fills them with the background colour)"
        )),
        other => other,
    })?;
    for m in &merged.missing {
        eprintln!("lancer: warning: missing {m}");
    }
    if merged.filled_pixels > 0 {
        eprintln!(
            "lancer: warning: {} pixels filled with the background colour",
            merged.filled_pixels
        );
    }
    film::write_image(&merged.image, &args.output)?;
    eprintln!(
        "lancer: {} parts merged into {} ({}x{})",
        parts.len(),
        args.output.display(),
        merged.image.width,
        merged.image.height
    );
    Ok(())
}
