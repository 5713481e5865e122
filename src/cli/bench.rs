//! `lancer bench`: run time against error (or a sample count against a converged render) as
//! a Markdown table or JSON, and an SVG plot.

use lancer::{Error, Scene};

use super::args::BenchArgs;
use super::{check_report_path, print_out, write_atomically};

pub fn run(args: BenchArgs) -> Result<(), Error> {
    if let Some(plot) = &args.plot {
        check_report_path(plot, "svg", &[&args.scene])?;
    }
    let mut scene = Scene::load_with(&args.scene, &args.settings.load_options())?;
    scene.apply(&args.settings.to_override())?;
    let rows = match args.sampling.map(lancer::accuracy::SampleCount::from) {
        None => lancer::accuracy::run_time_vs_error(&scene, args.runs as usize)?,
        Some(count) => {
            let values = args.values.clone().unwrap_or(vec![1, 4, 16, 64, 256]);
            let converged = args.converged.unwrap_or(1024);
            for n in values.iter().chain([&converged]) {
                let mut s = scene.settings;
                count.set(&mut s, *n);
                s.validate().map_err(|e| match e {
                    Error::Setting { key, message } => {
                        Error::setting(format!("--sampling {key}"), message)
                    }
                    other => other,
                })?;
            }
            lancer::accuracy::sampling_rows(&scene, count, &values, converged, args.runs as usize)?
        }
    };
    if args.json {
        print_out(&format!(
            "{}\n",
            serde_json::to_string_pretty(&rows).expect("rows serialise")
        ))?;
    } else {
        print_out(&super::report::markdown_table(&rows))?;
    }
    if let Some(plot) = &args.plot {
        let title = format!(
            "{}: {}x{}, max depth {}",
            args.scene.display(),
            scene.settings.width,
            scene.settings.height,
            scene.settings.max_depth
        );
        write_atomically(plot, super::report::svg_plot(&rows, &title).as_bytes())?;
    }
    Ok(())
}
