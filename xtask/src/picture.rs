//! Pictures of the studies: a log–log scatter plot as SVG, and any SVG rasterised to PNG
//! (resvg, text in DejaVu Sans, which ships with floc: no system font is read or needed).

use std::path::Path;

use anyhow::{Context, Result};

/// One series of a plot: its name, colour and (x, y) points (both > 0), and whether a line
/// joins the points in their order (else a scatter).
pub struct Series {
    pub name: String,
    pub colour: &'static str,
    pub points: Vec<(f64, f64)>,
    pub joined: bool,
}

/// A log–log plot of `series` with an optional horizontal dashed line (value, label).
pub fn loglog_svg(
    title: &str,
    xlabel: &str,
    ylabel: &str,
    series: &[Series],
    line: Option<(f64, &str)>,
) -> String {
    let (w, h) = (640.0, 420.0);
    let (l, r, t, b) = (78.0, 24.0, 40.0, 56.0);
    let finite = |v: f64| v > 0.0 && v.is_finite();
    let xs: Vec<f64> = series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.0))
        .filter(|&v| finite(v))
        .collect();
    let mut ys: Vec<f64> = series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.1))
        .filter(|&v| finite(v))
        .collect();
    if let Some((v, _)) = line {
        if finite(v) {
            ys.push(v);
        }
    }
    let range = |v: &[f64]| -> (f64, f64) {
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if !lo.is_finite() {
            return (0.0, 1.0);
        }
        let (mut a, mut b) = (lo.log10().floor(), hi.log10().ceil());
        if b - a < 1.0 {
            b = a + 1.0;
        }
        if a == b {
            a -= 1.0;
        }
        (a, b)
    };
    let ((x0, x1), (y0, y1)) = (range(&xs), range(&ys));
    let px = |x: f64| l + (x.log10() - x0) / (x1 - x0) * (w - l - r);
    let py = |y: f64| h - b - (y.log10() - y0) / (y1 - y0) * (h - t - b);
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" font-family=\"sans-serif\" font-size=\"12\">\n\
         <rect width=\"{w}\" height=\"{h}\" fill=\"white\"/>\n\
         <text x=\"{}\" y=\"22\" text-anchor=\"middle\" font-size=\"14\">{}</text>\n",
        w / 2.0,
        esc(title)
    );
    // Decade grid and labels.
    let mut d = x0;
    while d <= x1 + 1e-9 {
        let x = l + (d - x0) / (x1 - x0) * (w - l - r);
        s.push_str(&format!(
            "<line x1=\"{x:.1}\" y1=\"{t}\" x2=\"{x:.1}\" y2=\"{}\" stroke=\"#ddd\"/>\n<text x=\"{x:.1}\" y=\"{}\" text-anchor=\"middle\">1e{d:.0}</text>\n",
            h - b,
            h - b + 16.0
        ));
        d += 1.0;
    }
    let mut d = y0;
    while d <= y1 + 1e-9 {
        let y = h - b - (d - y0) / (y1 - y0) * (h - t - b);
        s.push_str(&format!(
            "<line x1=\"{l}\" y1=\"{y:.1}\" x2=\"{}\" y2=\"{y:.1}\" stroke=\"#ddd\"/>\n<text x=\"{}\" y=\"{:.1}\" text-anchor=\"end\">1e{d:.0}</text>\n",
            w - r,
            l - 6.0,
            y + 4.0
        ));
        d += 1.0;
    }
    s.push_str(&format!(
        "<rect x=\"{l}\" y=\"{t}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"black\"/>\n\
         <text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{}</text>\n\
         <text x=\"18\" y=\"{}\" text-anchor=\"middle\" transform=\"rotate(-90 18 {})\">{}</text>\n",
        w - l - r,
        h - t - b,
        l + (w - l - r) / 2.0,
        h - 14.0,
        esc(xlabel),
        t + (h - t - b) / 2.0,
        t + (h - t - b) / 2.0,
        esc(ylabel)
    ));
    if let Some((v, label)) = line {
        if finite(v) {
            let y = py(v);
            s.push_str(&format!(
                "<line x1=\"{l}\" y1=\"{y:.1}\" x2=\"{}\" y2=\"{y:.1}\" stroke=\"#c00\" stroke-dasharray=\"6 4\"/>\n<text x=\"{}\" y=\"{:.1}\" text-anchor=\"end\" fill=\"#c00\">{}</text>\n",
                w - r,
                w - r - 4.0,
                y - 4.0,
                esc(label)
            ));
        }
    }
    for (k, se) in series.iter().enumerate() {
        let pts: Vec<(f64, f64)> = se
            .points
            .iter()
            .copied()
            .filter(|p| finite(p.0) && finite(p.1))
            .collect();
        if se.joined && pts.len() > 1 {
            let path: Vec<String> = pts
                .iter()
                .map(|&(x, y)| format!("{:.1},{:.1}", px(x), py(y)))
                .collect();
            s.push_str(&format!(
                "<polyline points=\"{}\" fill=\"none\" stroke=\"{}\" stroke-width=\"1.5\"/>\n",
                path.join(" "),
                se.colour
            ));
        }
        for &(x, y) in &pts {
            s.push_str(&format!(
                "<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"4\" fill=\"{}\"/>\n",
                px(x),
                py(y),
                se.colour
            ));
        }
        if series.len() > 1 || !se.name.is_empty() {
            let ly = t + 16.0 + 16.0 * k as f64;
            s.push_str(&format!(
                "<circle cx=\"{}\" cy=\"{:.1}\" r=\"4\" fill=\"{}\"/><text x=\"{}\" y=\"{:.1}\">{}</text>\n",
                l + 12.0,
                ly - 4.0,
                se.colour,
                l + 22.0,
                ly,
                esc(&se.name)
            ));
        }
    }
    s.push_str("</svg>\n");
    s
}

/// XML-escapes text.
pub fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

/// The font every picture's text is drawn in: DejaVu Sans, shipped with floc
/// (xtask/fonts/, its licence in LICENSE-DejaVu.txt there), so that a PNG has its labels on a
/// machine without any system font.
const FONT: &[u8] = include_bytes!("../fonts/DejaVuSans.ttf");
/// The family name of [`FONT`].
const FONT_FAMILY: &str = "DejaVu Sans";

/// A font database holding only the shipped font, with every generic family (`sans-serif`,
/// `serif`, `monospace`, ...) pointed at it: the pictures look the same on every machine, and
/// need no font installed.
fn font_database() -> resvg::usvg::fontdb::Database {
    let mut db = resvg::usvg::fontdb::Database::new();
    db.load_font_data(FONT.to_vec());
    db.set_sans_serif_family(FONT_FAMILY);
    db.set_serif_family(FONT_FAMILY);
    db.set_monospace_family(FONT_FAMILY);
    db.set_cursive_family(FONT_FAMILY);
    db.set_fantasy_family(FONT_FAMILY);
    db
}

/// Rasterises `svg` to a PNG at `path` (twice the SVG's pixel size).
pub fn write_png(svg: &str, path: &Path) -> Result<()> {
    use resvg::{tiny_skia, usvg};
    let opt = usvg::Options {
        fontdb: std::sync::Arc::new(font_database()),
        ..usvg::Options::default()
    };
    let tree = usvg::Tree::from_str(svg, &opt)
        .with_context(|| format!("{}: the SVG does not parse", path.display()))?;
    let size = tree.size().to_int_size();
    let mut pixmap = tiny_skia::Pixmap::new(2 * size.width(), 2 * size.height()).context("PNG size")?;
    resvg::render(
        &tree,
        tiny_skia::Transform::from_scale(2.0, 2.0),
        &mut pixmap.as_mut(),
    );
    let png = pixmap.encode_png().context("PNG encoding")?;
    std::fs::write(path, png).with_context(|| format!("writing {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pictures_use_the_shipped_font_alone() {
        // No system font is read: the database holds the shipped face and nothing else, and
        // the generic sans-serif of the SVGs resolves to it.
        let db = font_database();
        let faces: Vec<_> = db.faces().collect();
        assert_eq!(faces.len(), 1, "{} faces", faces.len());
        assert!(faces[0].families.iter().any(|(n, _)| n == FONT_FAMILY));
        let query = resvg::usvg::fontdb::Query {
            families: &[resvg::usvg::fontdb::Family::SansSerif],
            ..Default::default()
        };
        assert_eq!(db.query(&query), Some(faces[0].id));
    }

    #[test]
    fn a_plot_renders_to_a_png_with_ink_where_the_points_are() {
        let svg = loglog_svg(
            "test",
            "run time (s)",
            "error",
            &[Series {
                name: "case".into(),
                colour: "#1f77b4",
                points: vec![(1e-2, 1e-1), (1e-1, 1e-2), (1.0, 1e-3)],
                joined: true,
            }],
            Some((5e-3, "tolerance")),
        );
        let dir = std::env::temp_dir().join(format!("floc-picture-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("p.png");
        write_png(&svg, &path).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        // Decode: the pixel at the first point's centre is the series colour, a corner is white.
        let pix = resvg::tiny_skia::Pixmap::decode_png(&bytes).unwrap();
        let at = |x: f64, y: f64| pix.pixel((2.0 * x) as u32, (2.0 * y) as u32).unwrap();
        let (l, r, t, b, w, h) = (78.0, 24.0, 40.0, 56.0, 640.0, 420.0);
        // x range 1e-2..1e0, y range 1e-3..1e-1: the first point sits at the left, top.
        let p = at(l, t);
        assert!(p.blue() > 150 && p.red() < 100, "{p:?}");
        // The title is drawn (a font was found): some dark ink in its band.
        let ink = (200..440).any(|x| (8..26).any(|y| at(x as f64, y as f64).red() < 100));
        assert!(ink, "no text rendered");
        let c = at(w - r - 2.0, h - b - 30.0);
        assert_eq!((c.red(), c.green(), c.blue()), (255, 255, 255));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
