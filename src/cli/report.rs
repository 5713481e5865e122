//! Reports of the CLI's figures: the render summary line, `lancer compare`'s text, and
//! `lancer bench`'s Markdown table and SVG plot of time against error (the library gives the
//! figures; how they are shown is the command line's).

use std::path::Path;

use lancer::accuracy::Row;
use lancer::film::compare::Comparison;

use super::render::Stats;

/// The rows as a Markdown table.
pub fn markdown_table(rows: &[Row]) -> String {
    let mut t = String::from(
        "| variant | render_ms | rays | against | RMSE | max abs | pixels > 0 levels | > 2 levels | largest |\n\
         | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n",
    );
    for r in rows {
        let e = &r.error;
        t.push_str(&format!(
            "| {} | {:.1} | {} | {} | {:.2e} | {:.2e} | {:.3} % | {:.3} % | {} |\n",
            r.label,
            r.render_ms,
            r.rays,
            r.baseline,
            e.rmse,
            e.max_abs,
            e.percent_over_0,
            e.percent_over_2,
            e.max_levels
        ));
    }
    t
}

/// An SVG scatter plot of render time (x, linear) against RMSE (y, logarithmic; exact variants
/// drawn on the bottom line), one colour per group, each point labelled. Baselines compared
/// with themselves (the reference) are left out, so the fast variants fill the width.
pub fn svg_plot(rows: &[Row], title: &str) -> String {
    let rows: Vec<&Row> = rows.iter().filter(|r| r.baseline != "itself").collect();
    let (w, h, left, right, top, bottom) = (760.0, 480.0, 80.0, 220.0, 40.0, 60.0);
    let (pw, ph) = (w - left - right, h - top - bottom);
    let max_ms = rows.iter().map(|r| r.render_ms).fold(1e-9, f64::max) * 1.05;
    let floor = 1e-7f64;
    let max_err = rows
        .iter()
        .map(|r| r.error.rmse)
        .fold(floor * 10.0, f64::max)
        * 2.0;
    let (lmin, lmax) = (floor.log10(), max_err.log10());
    let x = |ms: f64| left + pw * ms / max_ms;
    let y = |e: f64| top + ph * (1.0 - (e.max(floor).log10() - lmin) / (lmax - lmin));
    let colour = |g: &str| match g {
        "engine" => "#1f77b4",
        "cutoff" => "#d62728",
        "sampling" => "#9467bd",
        _ => "#2ca02c",
    };
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" font-family=\"sans-serif\" font-size=\"11\">\n\
         <rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n\
         <text x=\"{left}\" y=\"22\" font-size=\"14\">{}</text>\n\
         <line x1=\"{left}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"black\"/>\n\
         <line x1=\"{left}\" y1=\"{top}\" x2=\"{left}\" y2=\"{}\" stroke=\"black\"/>\n\
         <text x=\"{}\" y=\"{}\" text-anchor=\"middle\">render time (ms)</text>\n\
         <text x=\"18\" y=\"{}\" transform=\"rotate(-90 18 {})\" text-anchor=\"middle\">RMSE against baseline (log; bottom line: exact)</text>\n",
        escape(title),
        top + ph,
        left + pw,
        top + ph,
        top + ph,
        left + pw / 2.0,
        h - 20.0,
        top + ph / 2.0,
        top + ph / 2.0
    );
    for i in 0..=4 {
        let ms = max_ms * i as f64 / 4.0;
        s.push_str(&format!(
            "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\">{ms:.0}</text>\n",
            x(ms),
            top + ph + 16.0
        ));
    }
    let mut decade = lmin.ceil() as i32;
    while decade as f64 <= lmax {
        let yy = y(10f64.powi(decade));
        s.push_str(&format!(
            "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"end\">1e{decade}</text>\n<line x1=\"{left}\" y1=\"{yy:.1}\" x2=\"{:.1}\" y2=\"{yy:.1}\" stroke=\"#ddd\"/>\n",
            left - 6.0,
            yy + 4.0,
            left + pw
        ));
        decade += 1;
    }
    for r in &rows {
        let (px, py) = (x(r.render_ms), y(r.error.rmse));
        s.push_str(&format!(
            "<circle cx=\"{px:.1}\" cy=\"{py:.1}\" r=\"4\" fill=\"{}\"/>\n<text x=\"{:.1}\" y=\"{:.1}\">{}</text>\n",
            colour(r.group),
            px + 6.0,
            py - 4.0,
            escape(&r.label)
        ));
    }
    s.push_str("</svg>\n");
    s
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// `lancer compare`'s line.
pub fn comparison_line(c: &Comparison) -> String {
    format!(
        "{}x{}: RMSE {:.3e}, PSNR {:.2} dB, max abs {:.3e}, mean abs {:.3e}; pixels differing by > 0 levels: {} ({:.4} %), > 1: {} ({:.4} %), > 2: {} ({:.4} %); largest difference {} levels\n",
        c.width,
        c.height,
        c.rmse,
        c.psnr_db,
        c.max_abs,
        c.mean_abs,
        c.pixels_over_0,
        c.percent_over_0,
        c.pixels_over_1,
        c.percent_over_1,
        c.pixels_over_2,
        c.percent_over_2,
        c.max_levels
    )
}

/// `lancer render`'s summary line.
pub fn render_line(s: &Stats, output: &Path) -> String {
    let r = &s.rays;
    format!(
        "lancer: {} triangles, {}x{} depth {} spp {}, {} engine, {} threads | load {:.1} ms, build {:.1} ms, render {:.1} ms, write {:.1} ms, total {:.1} ms | rays {} primary, {} shadow, {} reflection, {} refraction{} | {:.2} Mrays/s | {} background pixels -> {}",
        s.triangles,
        s.width,
        s.height,
        s.max_depth,
        s.spp,
        s.engine,
        s.threads,
        s.load_ms,
        s.build_ms,
        s.render_ms,
        s.write_ms,
        s.total_ms,
        r.primary,
        r.shadow,
        r.reflection,
        r.refraction,
        [
            (r.glossy, "glossy"),
            (r.diffuse, "diffuse"),
            (r.occlusion, "occlusion")
        ]
        .iter()
        .filter(|(n, _)| *n > 0)
        .map(|(n, k)| format!(", {n} {k}"))
        .collect::<String>(),
        s.mrays_per_s,
        s.background_pixels,
        output.display()
    )
}
