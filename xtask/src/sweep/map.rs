//! The regime maps: one SVG (and its PNG) per settings × model × α, regime as colour and the
//! aggregates' shape as a marker.

use std::fmt::Write as _;

use floc_analysis::{Regime, REGIME_HIGH_ABOVE, REGIME_LOW_BELOW};

/// A map cell.
#[derive(Clone, Debug)]
pub(super) struct MapCell {
    pub(super) regime: Regime,
    pub(super) n_star: f64,
    pub(super) shape: String,
    /// mean ± 2 SE of n* crosses a regime threshold.
    pub(super) uncertain: bool,
    /// A run of the cell ended before its steady state.
    pub(super) unsteady: bool,
}

/// The marker of an aggregate shape, centred at (x, y): a line for threads, a long bar for
/// cylinders, an ellipse for prolate spheroids, a flat one for oblate, a circle for compact
/// spheroids, a dot for lone primaries.
fn shape_marker(shape: &str, x: f64, y: f64) -> String {
    let style = "fill=\"#444\" stroke=\"#222\"";
    match shape {
        "thread" => format!("<path d=\"M{} {y} l6 -5 l6 10 l6 -10 l6 10 l6 -5\" fill=\"none\" stroke=\"#222\" stroke-width=\"2\"/>", x - 15.0),
        "cylinder" => format!("<rect x=\"{}\" y=\"{}\" width=\"28\" height=\"8\" rx=\"3\" {style}/>", x - 14.0, y - 4.0),
        "prolate_spheroid" => format!("<ellipse cx=\"{x}\" cy=\"{y}\" rx=\"12\" ry=\"6\" {style}/>"),
        "oblate_spheroid" => format!("<ellipse cx=\"{x}\" cy=\"{y}\" rx=\"11\" ry=\"3\" {style}/>"),
        "compact_spheroid" => format!("<circle cx=\"{x}\" cy=\"{y}\" r=\"8\" {style}/>"),
        "lone_primary" => format!("<circle cx=\"{x}\" cy=\"{y}\" r=\"2.5\" {style}/>"),
        _ => String::new(),
    }
}

/// Regime map as the reference study draws it: Ad (x, log spacing) against Re (y, log
/// spacing), regime as colour, the shape of the aggregates as a marker, n* in each cell;
/// thick lines where the regime changes between neighbouring cells, a dashed frame and "?"
/// where the regime is uncertain, "†" where a run ended before its steady state.
pub(super) fn map_svg(title: &str, res: &[f64], ads: &[f64], cells: &[Vec<Option<MapCell>>]) -> String {
    let (cw, ch, left, top) = (130.0, 70.0, 90.0, 50.0);
    // Wide enough for the title and the legend however few the columns.
    let (w, h) = (
        (left + cw * ads.len() as f64 + 20.0).max(640.0),
        top + ch * res.len() as f64 + 90.0,
    );
    let mut s = format!("<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" font-family=\"sans-serif\" font-size=\"12\">\n");
    // An SVG without a background is transparent, and so is its PNG: white, as on paper.
    let _ = writeln!(s, "<rect width=\"{w}\" height=\"{h}\" fill=\"white\"/>");
    let _ = writeln!(s, "<text x=\"{}\" y=\"25\" font-size=\"15\" text-anchor=\"middle\">{title}: agglomeration regimes</text>", w / 2.0);
    for (i, re) in res.iter().enumerate() {
        let y = top + ch * i as f64;
        let _ = writeln!(
            s,
            "<text x=\"{}\" y=\"{}\" text-anchor=\"end\">Re {re}</text>",
            left - 8.0,
            y + ch / 2.0 + 4.0
        );
        for (j, ad) in ads.iter().enumerate() {
            let x = left + cw * j as f64;
            if i == 0 {
                let _ = writeln!(
                    s,
                    "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">Ad {ad:e}</text>",
                    x + cw / 2.0,
                    top + ch * res.len() as f64 + 20.0
                );
            }
            let cell = cells[i][j].as_ref();
            let fill = match cell.map(|c| c.regime) {
                Some(Regime::Low) => "#cfe3f3",
                Some(Regime::Intermediate) => "#f8e2a0",
                Some(Regime::High) => "#f2a07b",
                None => "#eeeeee",
            };
            let dash = if cell.is_some_and(|c| c.uncertain) {
                " stroke-dasharray=\"6 4\" stroke-width=\"2\""
            } else {
                ""
            };
            let _ = writeln!(
                s,
                "<rect x=\"{x}\" y=\"{y}\" width=\"{cw}\" height=\"{ch}\" fill=\"{fill}\" stroke=\"#999\"{dash}/>"
            );
            match cell {
                Some(c) => {
                    let _ = writeln!(
                        s,
                        "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">n* = {:.3}{}{}</text>",
                        x + cw / 2.0,
                        y + 20.0,
                        c.n_star,
                        if c.uncertain { " ?" } else { "" },
                        if c.unsteady { " †" } else { "" }
                    );
                    s.push_str(&shape_marker(&c.shape, x + cw / 2.0, y + 38.0));
                    s.push('\n');
                    let _ = writeln!(
                        s,
                        "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\" font-size=\"10\">{}</text>",
                        x + cw / 2.0,
                        y + ch - 8.0,
                        c.shape.replace('_', " ")
                    );
                }
                None => {
                    let _ = writeln!(
                        s,
                        "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">not run</text>",
                        x + cw / 2.0,
                        y + ch / 2.0 + 4.0
                    );
                }
            }
            // Regime boundaries.
            let r = cell.map(|c| c.regime);
            if j + 1 < ads.len() && r != cells[i][j + 1].as_ref().map(|c| c.regime) {
                let _ = writeln!(
                    s,
                    "<line x1=\"{0}\" y1=\"{y}\" x2=\"{0}\" y2=\"{1}\" stroke=\"black\" stroke-width=\"3\"/>",
                    x + cw,
                    y + ch
                );
            }
            if i + 1 < res.len() && r != cells[i + 1][j].as_ref().map(|c| c.regime) {
                let _ = writeln!(
                    s,
                    "<line x1=\"{x}\" y1=\"{0}\" x2=\"{1}\" y2=\"{0}\" stroke=\"black\" stroke-width=\"3\"/>",
                    y + ch,
                    x + cw
                );
            }
        }
    }
    let _ = writeln!(
        s,
        "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">adhesion number Ad (log spacing) →</text>",
        left + cw * ads.len() as f64 / 2.0,
        top + ch * res.len() as f64 + 42.0
    );
    let _ = writeln!(
        s,
        "<text transform=\"translate(16 {}) rotate(-90)\" text-anchor=\"middle\">Re (log spacing) →</text>",
        top + ch * res.len() as f64 / 2.0
    );
    // Legend: regimes and their n* bounds.
    let ly = h - 22.0;
    let mut lx = left;
    for (fill, label) in [
        ("#cfe3f3", format!("low, n* &lt; {REGIME_LOW_BELOW}")),
        ("#f8e2a0", "intermediate".to_string()),
        ("#f2a07b", format!("high, n* &gt; {REGIME_HIGH_ABOVE}")),
    ] {
        let _ = writeln!(s, "<rect x=\"{lx}\" y=\"{}\" width=\"14\" height=\"14\" fill=\"{fill}\" stroke=\"#999\"/><text x=\"{}\" y=\"{}\">{label}</text>", ly - 11.0, lx + 18.0, ly);
        lx += 130.0;
    }
    let _ = writeln!(s, "<text x=\"{lx}\" y=\"{ly}\">? uncertain  † not steady</text>");
    s.push_str("</svg>\n");
    s
}
