//! `lancer compare`: the error between two images, as text or JSON, and a false-colour
//! difference picture.

use lancer::{Error, film};

use super::args::CompareArgs;
use super::{print_out, same_file};

pub fn run(args: CompareArgs) -> Result<(), Error> {
    if let Some(diff) = &args.diff {
        film::check_output_path(diff)?;
        if same_file(diff, &args.a) || same_file(diff, &args.b) {
            return Err(Error::output(
                diff,
                "is one of the images compared: choose another --diff path",
            ));
        }
    }
    let film::compare::FileComparison { a, b, figures: c } =
        film::compare::compare_files(&args.a, &args.b)?;
    if let Some(diff) = &args.diff {
        film::write_image(&film::compare::difference_image(&a, &b)?, diff)?;
    }
    if args.json {
        print_out(&format!(
            "{}\n",
            serde_json::to_string_pretty(&c).expect("figures serialise")
        ))?;
    } else {
        print_out(&super::report::comparison_line(&c))?;
    }
    Ok(())
}
