//! SVG drawing of the pen (tiles, lamp) with the robot's path for chosen trials.
//!
//! Plain SVG text: 200 px per metre, north up. Each path is a polyline from its start
//! (a hollow circle) to its end (the robot's disc at its last pose, with a heading tick),
//! one colour per trial, with a legend.
use crate::geom::{monitored_cell, tile_rect, LAMP_XY, PEN_SIDE_M, ROBOT_RADIUS_M, TILES_PER_SIDE};
use crate::rig::Trajectory;
use msgs::Tile;
use std::fmt::Write;

const PX_PER_M: f64 = 200.0;
const MARGIN: f64 = 30.0;
const LEGEND_W: f64 = 280.0;
const COLOURS: [&str; 8] = ["#d62728", "#1f77b4", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf", "#8c564b", "#e377c2"];

fn px(x: f64) -> f64 {
    MARGIN + x * PX_PER_M
}
fn py(y: f64) -> f64 {
    MARGIN + (PEN_SIDE_M - y) * PX_PER_M
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

/// The pen with the paths of `trajectories`, titled `title`; `labels[i]` (if given) names
/// trajectory `i` in the legend (default: "trial N").
pub fn pen_svg(title: &str, trajectories: &[Trajectory], labels: &[String]) -> String {
    let side = PEN_SIDE_M * PX_PER_M;
    let w = side + 2.0 * MARGIN + LEGEND_W;
    let h = side + 2.0 * MARGIN + 20.0;
    let mut s = String::new();
    // Writing into a String cannot fail.
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w:.0}" height="{h:.0}" viewBox="0 0 {w:.0} {h:.0}" font-family="sans-serif" font-size="12">"#
    );
    let _ = writeln!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let _ = writeln!(s, r#"<text x="{MARGIN}" y="18" font-size="14">{}</text>"#, escape(title));
    draw_pen(&mut s, side);
    for (i, tr) in trajectories.iter().enumerate() {
        let col = COLOURS[i % COLOURS.len()];
        if tr.points.is_empty() {
            continue;
        }
        let mut pts = String::new();
        for p in &tr.points {
            let _ = write!(pts, "{:.1},{:.1} ", px(p.x), py(p.y));
        }
        let _ = writeln!(
            s,
            r#"<polyline points="{}" fill="none" stroke="{col}" stroke-width="2" stroke-opacity="0.85"/>"#,
            pts.trim_end()
        );
        let a = tr.points[0];
        let z = tr.points[tr.points.len() - 1];
        let _ = writeln!(
            s,
            r#"<circle cx="{:.1}" cy="{:.1}" r="5" fill="none" stroke="{col}" stroke-width="2"/>"#,
            px(a.x),
            py(a.y)
        );
        let rr = ROBOT_RADIUS_M * PX_PER_M;
        let _ = writeln!(
            s,
            r#"<circle cx="{:.1}" cy="{:.1}" r="{rr:.1}" fill="{col}" fill-opacity="0.25" stroke="{col}"/><line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="{col}" stroke-width="2"/>"#,
            px(z.x),
            py(z.y),
            px(z.x),
            py(z.y),
            px(z.x + ROBOT_RADIUS_M * z.heading.cos()),
            py(z.y + ROBOT_RADIUS_M * z.heading.sin())
        );
        let label = labels.get(i).cloned().unwrap_or_else(|| format!("trial {}", tr.trial));
        let ly = MARGIN + 10.0 + 20.0 * i as f64;
        let lx = MARGIN + side + 15.0;
        let _ = writeln!(
            s,
            r#"<line x1="{lx:.1}" y1="{ly:.1}" x2="{:.1}" y2="{ly:.1}" stroke="{col}" stroke-width="3"/><text x="{:.1}" y="{:.1}">{}</text>"#,
            lx + 20.0,
            lx + 26.0,
            ly + 4.0,
            escape(&label)
        );
    }
    let _ = writeln!(
        s,
        r##"<text x="{MARGIN}" y="{:.1}" fill="#606060">2.70 m square pen, 0.54 m tiles; circle = start, disc = end</text>"##,
        h - 8.0
    );
    s.push_str("</svg>\n");
    s
}

/// The tiles (the monitored three named), the walls and the lamp.
fn draw_pen(s: &mut String, side: f64) {
    for c in 0..TILES_PER_SIDE {
        for r in 0..TILES_PER_SIDE {
            let t = tile_rect(c, r);
            let fill = [(Tile::Home, "#b0b0b0"), (Tile::Black, "#202020"), (Tile::White, "#ffffff")]
                .iter()
                .find(|(tile, _)| monitored_cell(*tile) == Some((c, r)))
                .map(|(_, f)| *f)
                .unwrap_or("#f3efe4");
            let _ = writeln!(
                s,
                r##"<rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="{fill}" stroke="#c8c0b0" stroke-width="1"/>"##,
                px(t.x0),
                py(t.y1),
                (t.x1 - t.x0) * PX_PER_M,
                (t.y1 - t.y0) * PX_PER_M
            );
        }
    }
    for (tile, name, colour) in
        [(Tile::Home, "home", "#000"), (Tile::Black, "black", "#fff"), (Tile::White, "white", "#000")]
    {
        if let Some((c, r)) = monitored_cell(tile) {
            let (cx, cy) = tile_rect(c, r).centre();
            let _ = writeln!(
                s,
                r#"<text x="{:.1}" y="{:.1}" fill="{colour}" text-anchor="middle">{name}</text>"#,
                px(cx),
                py(cy) + 4.0
            );
        }
    }
    let _ = writeln!(
        s,
        r##"<rect x="{MARGIN}" y="{MARGIN}" width="{side:.1}" height="{side:.1}" fill="none" stroke="#404040" stroke-width="4"/>"##
    );
    let _ = writeln!(
        s,
        r##"<circle cx="{:.1}" cy="{:.1}" r="9" fill="#ffd700" stroke="#a08000" stroke-width="2"/><text x="{:.1}" y="{:.1}" text-anchor="middle">lamp</text>"##,
        px(LAMP_XY.0),
        py(LAMP_XY.1),
        px(LAMP_XY.0),
        py(LAMP_XY.1) - 12.0
    );
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rig::PosePoint;

    #[test]
    fn draws_tiles_lamp_and_paths() {
        let t = Trajectory {
            trial: 7,
            points: vec![
                PosePoint { t_s: 0.0, x: 1.35, y: 0.3, heading: 1.57 },
                PosePoint { t_s: 1.0, x: 1.35, y: 0.6, heading: 1.57 },
            ],
        };
        let s = pen_svg("a <test>", &[t], &[]);
        assert!(s.starts_with("<svg") && s.trim_end().ends_with("</svg>"));
        assert_eq!(s.matches("<rect").count(), 25 + 2, "25 tiles, the background, the walls");
        assert!(s.contains("a &lt;test&gt;"));
        assert!(s.contains("trial 7"));
        // (1.35, 0.3) → x = 30 + 270, y = 30 + (2.7 - 0.3)·200 = 510.
        assert!(s.contains(r#"points="300.0,510.0 300.0,450.0""#), "{s}");
    }
}
