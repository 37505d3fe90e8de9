//! Tests of the drawn SVG and PNG, the ranges and errors, and decimation.

use super::*;
use std::collections::{HashMap, HashSet};

use super::figure::min_max;

// --- a small SVG reader: enough for what plotters writes ---------------

/// Every `<tag ...>` element's attributes, in document order.
fn elements(svg: &str, tag: &str) -> Vec<HashMap<String, String>> {
    let open = format!("<{tag} ");
    let mut out = vec![];
    let mut rest = svg;
    while let Some(at) = rest.find(&open) {
        rest = &rest[at + open.len()..];
        let end = rest.find('>').expect("unterminated tag");
        out.push(attributes(&rest[..end]));
        rest = &rest[end..];
    }
    out
}

fn attributes(mut s: &str) -> HashMap<String, String> {
    let mut map = HashMap::new();
    while let Some(eq) = s.find("=\"") {
        let key = s[..eq].trim().to_string();
        let after = &s[eq + 2..];
        let close = after.find('"').expect("unterminated attribute");
        map.insert(key, after[..close].to_string());
        s = &after[close + 1..];
    }
    map
}

/// `<text>` elements: (attributes, content).
fn texts(svg: &str) -> Vec<(HashMap<String, String>, String)> {
    let mut out = vec![];
    let mut rest = svg;
    while let Some(at) = rest.find("<text ") {
        rest = &rest[at + 6..];
        let end = rest.find('>').unwrap();
        let attrs = attributes(&rest[..end]);
        let close = rest.find("</text>").unwrap();
        let content = rest[end + 1..close]
            .trim()
            .replace("&lt;", "<")
            .replace("&gt;", ">")
            .replace("&quot;", "\"")
            .replace("&apos;", "'")
            .replace("&amp;", "&");
        out.push((attrs, content));
        rest = &rest[close..];
    }
    out
}

fn parse_points(s: &str) -> Vec<(f64, f64)> {
    s.split_whitespace()
        .map(|p| {
            let (x, y) = p.split_once(',').unwrap();
            (x.parse().unwrap(), y.parse().unwrap())
        })
        .collect()
}

fn num(attrs: &HashMap<String, String>, key: &str) -> f64 {
    attrs[key].parse().unwrap()
}

/// Polylines of one stroke colour, as pixel point lists.
fn polylines(svg: &str, stroke: &str) -> Vec<Vec<(f64, f64)>> {
    elements(svg, "polyline")
        .into_iter()
        .filter(|a| a["stroke"] == stroke)
        .map(|a| parse_points(&a["points"]))
        .collect()
}

/// The data→pixel mapping of the plot, read from the drawn axes (the
/// longest black horizontal and vertical polylines) and the known
/// ranges, inverted with plotters' rule `p = p0 + floor(len * t)`.
struct Axes {
    left: f64,
    right: f64,
    top: f64,
    bottom: f64,
    x: (f64, f64),
    y: (f64, f64),
}

impl Axes {
    fn read(svg: &str, x: (f64, f64), y: (f64, f64)) -> Axes {
        let black = polylines(svg, "#000000");
        let span = |p: &Vec<(f64, f64)>, horizontal: bool| {
            if horizontal {
                (p[1].0 - p[0].0).abs()
            } else {
                (p[1].1 - p[0].1).abs()
            }
        };
        let longest = |horizontal: bool| {
            black
                .iter()
                .filter(|p| p.len() == 2)
                .filter(|p| {
                    if horizontal {
                        p[0].1 == p[1].1
                    } else {
                        p[0].0 == p[1].0
                    }
                })
                .max_by(|a, b| span(a, horizontal).total_cmp(&span(b, horizontal)))
                .cloned()
                .expect("axis line")
        };
        let xa = longest(true);
        let ya = longest(false);
        Axes {
            left: xa[0].0.min(xa[1].0),
            right: xa[0].0.max(xa[1].0),
            top: ya[0].1.min(ya[1].1),
            bottom: ya[0].1.max(ya[1].1),
            x,
            y,
        }
    }

    fn data_x(&self, px: f64) -> f64 {
        let t = (px - self.left + 0.5) / (self.right - self.left);
        self.x.0 + t * (self.x.1 - self.x.0)
    }

    fn data_y(&self, py: f64) -> f64 {
        let t = (self.bottom - py + 0.5) / (self.bottom - self.top);
        self.y.0 + t * (self.y.1 - self.y.0)
    }

    /// Half a pixel (plus plotters' 1e-3 px bias) in data units.
    fn tol_x(&self) -> f64 {
        0.502 * (self.x.1 - self.x.0) / (self.right - self.left)
    }

    fn tol_y(&self) -> f64 {
        0.502 * (self.y.1 - self.y.0) / (self.bottom - self.top)
    }
}

fn parabola(n: usize) -> (Vec<f64>, Vec<f64>) {
    let x: Vec<f64> = (0..n).map(|i| i as f64 / (n - 1) as f64).collect();
    let y = x.iter().map(|v| v * v).collect();
    (x, y)
}

/// A deterministic wiggly signal with spikes, sorted in x.
fn noisy(n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let x: Vec<f64> = (0..n).map(|i| i as f64 / (n - 1) as f64 * 3.0).collect();
    let y = x
        .iter()
        .map(|&t| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let r = (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
            let spike = if state % 997 < 1 { 3.0 } else { 0.0 };
            (7.0 * t).sin() + 0.3 * r + spike
        })
        .collect();
    (x, y)
}

const SIZE: (u32, u32) = (640, 480);

// --- SVG content ----------------------------------------------------------

#[test]
fn svg_line_points_map_back_to_data() {
    let (x, y) = parabola(50);
    let fig = Figure::new("fig_parabola", "y = x²", "x (m)", "y (m²)")
        .line("x²", Colour::Measured, x.clone(), y.clone())
        .with_x_range(0.0, 1.0)
        .with_y_range(0.0, 1.0);
    let svg = svg(&fig, SIZE).unwrap();
    let lines = polylines(&svg, &Colour::Measured.hex());
    assert_eq!(lines.len(), 1, "one unbroken line");
    let line = &lines[0];
    assert_eq!(line.len(), 50, "short series drawn as is");

    let axes = Axes::read(&svg, (0.0, 1.0), (0.0, 1.0));
    assert!(axes.right - axes.left > 400.0 && axes.bottom - axes.top > 250.0);
    for (i, &(px, py)) in line.iter().enumerate() {
        let (dx, dy) = (axes.data_x(px), axes.data_y(py));
        assert!(
            (dx - x[i]).abs() <= axes.tol_x(),
            "point {i}: x {dx} vs {}",
            x[i]
        );
        assert!(
            (dy - y[i]).abs() <= axes.tol_y(),
            "point {i}: y {dy} vs {}",
            y[i]
        );
    }
    // The ends sit on the plot's corners.
    assert_eq!(line[0], (axes.left, axes.bottom));
    assert_eq!(line[49], (axes.right, axes.top));

    // Tick labels: numbers below the x axis and left of the y axis, each
    // written at the pixel of its own value, together covering the range.
    let texts = texts(&svg);
    let ticks = |below: bool| -> Vec<(f64, f64)> {
        texts
            .iter()
            .filter_map(|(a, t)| t.parse::<f64>().ok().map(|v| (a, v)))
            .filter(|(a, _)| {
                if below {
                    num(a, "y") > axes.bottom
                } else {
                    num(a, "x") < axes.left
                }
            })
            .map(|(a, v)| (if below { num(a, "x") } else { num(a, "y") }, v))
            .collect()
    };
    let (xt, yt) = (ticks(true), ticks(false));
    assert!(
        xt.len() >= 3 && yt.len() >= 3,
        "x ticks {xt:?}, y ticks {yt:?}"
    );
    for &(px, v) in &xt {
        assert!(
            (axes.data_x(px) - v).abs() <= axes.tol_x(),
            "x tick {v} at {px}"
        );
    }
    for &(py, v) in &yt {
        assert!(
            (axes.data_y(py) - v).abs() <= axes.tol_y(),
            "y tick {v} at {py}"
        );
    }
    for t in [&xt, &yt] {
        let (lo, hi) = min_max(t.iter().map(|p| p.1)).unwrap();
        assert!(lo <= 1e-9 && hi >= 1.0 - 1e-9, "ticks {t:?} cover [0, 1]");
    }
    // Title and axis labels are there, escaped as needed.
    for s in ["y = x²", "x (m)", "y (m²)"] {
        assert!(texts.iter().any(|(_, t)| t == s), "text {s}");
    }
    // A single labelled series: no legend.
    assert!(!texts.iter().any(|(_, t)| t == "x²"));
}

#[test]
fn svg_is_an_inlineable_document() {
    let (x, y) = parabola(10);
    let fig = Figure::new("fig_doc", "T", "x", "y").line("", Colour::Fit, x, y);
    let svg = svg(&fig, (400, 300)).unwrap();
    assert!(svg.starts_with("<svg "), "{}", &svg[..40]);
    assert!(svg.trim_end().ends_with("</svg>"));
    let root = &elements(&svg, "svg")[0];
    assert_eq!(root["width"], "400");
    assert_eq!(root["height"], "300");
    assert_eq!(root["viewBox"], "0 0 400 300");
    assert_eq!(root["xmlns"], "http://www.w3.org/2000/svg");
    assert_eq!(svg.matches("<svg").count(), 1);
    // The white background.
    let bg = &elements(&svg, "rect")[0];
    assert_eq!(bg["fill"], "#FFFFFF");
    assert_eq!(
        (bg["width"].as_str(), bg["height"].as_str()),
        ("400", "300")
    );
}

#[test]
fn nan_splits_a_line_into_two_polylines() {
    let x: Vec<f64> = (0..20).map(f64::from).collect();
    let mut y: Vec<f64> = x.iter().map(|v| v.sin()).collect();
    y[10] = f64::NAN;
    let fig =
        Figure::new("fig_nan", "gap", "t (s)", "F (N)").line("F", Colour::Simulated, x.clone(), y);
    let svg = svg(&fig, SIZE).unwrap();
    let lines = polylines(&svg, &Colour::Simulated.hex());
    assert_eq!(lines.len(), 2, "{lines:?}");
    assert_eq!((lines[0].len(), lines[1].len()), (10, 9));
    // Nothing is drawn across the gap: the first run ends left of the
    // second's start.
    let (xr, yr) = fig.ranges().unwrap();
    let axes = Axes::read(&svg, xr, yr);
    assert!((axes.data_x(lines[0][9].0) - 9.0).abs() <= axes.tol_x());
    assert!((axes.data_x(lines[1][0].0) - 11.0).abs() <= axes.tol_x());
    // And the PNG draws it too, without failing.
    assert!(png(&fig, SIZE).is_ok());
}

#[test]
fn explicit_range_clips_lines_to_the_axes() {
    let (x, y) = noisy(400);
    let fig = Figure::new("fig_clip", "clipped", "x", "y")
        .line("", Colour::Measured, x, y)
        .with_x_range(0.5, 2.0)
        .with_y_range(-0.5, 0.5);
    let svg = svg(&fig, SIZE).unwrap();
    let axes = Axes::read(&svg, (0.5, 2.0), (-0.5, 0.5));
    let lines = polylines(&svg, &Colour::Measured.hex());
    assert!(lines.len() > 2, "the wiggle leaves and re-enters the box");
    for p in lines.iter().flatten() {
        assert!(p.0 >= axes.left && p.0 <= axes.right, "{p:?}");
        assert!(p.1 >= axes.top && p.1 <= axes.bottom, "{p:?}");
    }
}

#[test]
fn points_and_band_render_as_circles_and_polygon() {
    let x: Vec<f64> = (0..30).map(|i| f64::from(i) * 0.1).collect();
    let mid: Vec<f64> = x.iter().map(|v| v.cos()).collect();
    let lower: Vec<f64> = mid.iter().map(|v| v - 0.2).collect();
    let upper: Vec<f64> = mid.iter().map(|v| v + 0.3).collect();
    let px: Vec<f64> = (0..25).map(|i| f64::from(i) * 0.12).collect();
    let py: Vec<f64> = px.iter().map(|v| v.cos() + 0.05).collect();
    let fig = Figure::new("fig_mix", "mix", "t (s)", "v (m/s)")
        .band(
            "95 % band",
            Colour::Band,
            x.clone(),
            lower.clone(),
            upper.clone(),
        )
        .points("measured", Colour::Measured, px, py)
        .line("fit", Colour::Fit, x.clone(), mid);
    let svg = svg(&fig, SIZE).unwrap();

    let circles: Vec<_> = elements(&svg, "circle")
        .into_iter()
        .filter(|c| c["fill"] == Colour::Measured.hex())
        .collect();
    assert_eq!(circles.len(), 25 + 1, "25 points and the legend's sample");
    assert!(circles.iter().all(|c| c["r"] == "3"));

    let polygons: Vec<_> = elements(&svg, "polygon")
        .into_iter()
        .filter(|p| p["fill"] == Colour::Band.hex())
        .collect();
    assert_eq!(polygons.len(), 1);
    assert_eq!(polygons[0]["opacity"], "0.25");
    let poly = parse_points(&polygons[0]["points"]);
    assert_eq!(poly.len(), 60, "upper edge then lower edge");
    let (xr, yr) = fig.ranges().unwrap();
    let axes = Axes::read(&svg, xr, yr);
    let first = (axes.data_x(poly[0].0), axes.data_y(poly[0].1));
    let last = (axes.data_x(poly[59].0), axes.data_y(poly[59].1));
    assert!((first.0 - x[0]).abs() <= axes.tol_x() && (first.1 - upper[0]).abs() <= axes.tol_y());
    assert!((last.0 - x[0]).abs() <= axes.tol_x() && (last.1 - lower[0]).abs() <= axes.tol_y());
    let turn = (axes.data_x(poly[29].0), axes.data_y(poly[29].1));
    assert!((turn.0 - x[29]).abs() <= axes.tol_x() && (turn.1 - upper[29]).abs() <= axes.tol_y());

    // Three labelled series: a legend with every label, in order, and a
    // filled swatch for the band.
    let labels: Vec<String> = texts(&svg)
        .into_iter()
        .map(|(_, t)| t)
        .filter(|t| ["95 % band", "measured", "fit"].contains(&t.as_str()))
        .collect();
    assert_eq!(labels, ["95 % band", "measured", "fit"]);
    let swatches = elements(&svg, "rect")
        .into_iter()
        .filter(|r| r["fill"] == Colour::Band.hex())
        .count();
    assert_eq!(swatches, 1);

    // A NaN in the band splits it in two polygons.
    let mut broken = fig.clone();
    if let SeriesKind::Band { upper } = &mut broken.series[0].kind {
        upper[15] = f64::NAN;
    }
    let svg = super::svg(&broken, SIZE).unwrap();
    let polygons = elements(&svg, "polygon")
        .into_iter()
        .filter(|p| p["fill"] == Colour::Band.hex())
        .count();
    assert_eq!(polygons, 2);
}

// --- ranges and errors ------------------------------------------------------

fn close(a: (f64, f64), b: (f64, f64)) -> bool {
    (a.0 - b.0).abs() < 1e-12 && (a.1 - b.1).abs() < 1e-12
}

#[test]
fn ranges_have_margins_explicit_ranges_and_degenerate_widening() {
    let x: Vec<f64> = (0..=10).map(f64::from).collect();
    let y: Vec<f64> = x.iter().map(|v| v * 0.4 - 1.0).collect(); // -1 ..= 3
    let fig = Figure::new("fig_r", "", "", "").line("a", Colour::Measured, x.clone(), y.clone());
    let (xr, yr) = fig.ranges().unwrap();
    assert!(close(xr, (-0.3, 10.3)), "{xr:?}");
    assert!(close(yr, (-1.12, 3.12)), "{yr:?}");

    // NaN skipped; a band's upper edge counts; all series count.
    let mut y2 = y.clone();
    y2[3] = f64::NAN;
    let fig2 = Figure::new("fig_r2", "", "", "")
        .line("a", Colour::Measured, x.clone(), y2)
        .band(
            "b",
            Colour::Band,
            vec![2.0, f64::NAN, 12.0],
            vec![0.0, 50.0, 0.0],
            vec![1.0, 60.0, 5.0],
        );
    let (xr, yr) = fig2.ranges().unwrap();
    assert!(close(xr, (-0.36, 12.36)), "{xr:?}");
    assert!(close(yr, (-1.18, 5.18)), "{yr:?}");

    // Explicit x: used as is, and y covers the points inside it only.
    let fig3 = fig.clone().with_x_range(2.0, 4.0);
    let (xr, yr) = fig3.ranges().unwrap();
    assert_eq!(xr, (2.0, 4.0));
    assert!(close(yr, (-0.2 - 0.024, 0.6 + 0.024)), "{yr:?}");
    let fig4 = fig.clone().with_y_range(-5.0, 5.0);
    assert_eq!(fig4.ranges().unwrap().1, (-5.0, 5.0));

    // Degenerate: all equal.
    let flat =
        Figure::new("fig_flat", "", "", "").line("", Colour::Fit, vec![1.0, 1.0], vec![5.0, 5.0]);
    let (xr, yr) = flat.ranges().unwrap();
    assert!(close(xr, (0.95, 1.05)), "{xr:?}");
    assert!(close(yr, (4.75, 5.25)), "{yr:?}");
    let zero = Figure::new("fig_zero", "", "", "").points("", Colour::Fit, vec![0.0], vec![0.0]);
    assert_eq!(zero.ranges().unwrap(), ((-1.0, 1.0), (-1.0, 1.0)));
    let neg = Figure::new("fig_neg", "", "", "").points("", Colour::Fit, vec![-2.0], vec![-2.0]);
    assert!(close(neg.ranges().unwrap().0, (-2.1, -1.9)));
    // And it draws.
    assert!(svg(&zero, SIZE).is_ok());
    assert!(svg(&flat, SIZE).is_ok());
}

#[test]
fn errors_name_the_figure_and_the_series() {
    let msg = |r: Result<Ranges, PlotError>| r.unwrap_err().to_string();

    let bad = Figure::new("fig_len", "", "", "").line(
        "force",
        Colour::Measured,
        vec![1.0, 2.0],
        vec![1.0],
    );
    let m = msg(bad.ranges());
    assert!(
        m.contains("fig_len") && m.contains("force") && m.contains('2') && m.contains('1'),
        "{m}"
    );
    assert!(matches!(
        svg(&bad, SIZE),
        Err(PlotError::LengthMismatch { .. })
    ));
    assert!(matches!(
        png(&bad, SIZE),
        Err(PlotError::LengthMismatch { .. })
    ));

    let band = Figure::new("fig_band", "", "", "").band(
        "spread",
        Colour::Band,
        vec![1.0, 2.0],
        vec![0.0, 0.0],
        vec![1.0],
    );
    let m = msg(band.ranges());
    assert!(m.contains("fig_band") && m.contains("spread"), "{m}");
    assert!(matches!(band.ranges(), Err(PlotError::BandLength { .. })));

    let empty = Figure::new("fig_empty", "", "", "");
    assert!(msg(empty.ranges()).contains("fig_empty"));
    let nan = Figure::new("fig_nan_only", "", "", "").line(
        "v",
        Colour::Fit,
        vec![f64::NAN, 1.0],
        vec![1.0, f64::INFINITY],
    );
    let m = msg(nan.ranges());
    assert!(m.contains("fig_nan_only") && m.contains("no finite"), "{m}");
    assert!(matches!(svg(&nan, SIZE), Err(PlotError::NoData { .. })));
    assert!(matches!(png(&nan, SIZE), Err(PlotError::NoData { .. })));

    let ok =
        Figure::new("fig_ok", "", "", "").line("v", Colour::Fit, vec![0.0, 1.0], vec![0.0, 1.0]);
    for (lo, hi) in [
        (f64::NAN, 1.0),
        (0.0, f64::INFINITY),
        (1.0, 1.0),
        (2.0, 1.0),
        (-f64::MAX, f64::MAX),
    ] {
        let m = msg(ok.clone().with_x_range(lo, hi).ranges());
        assert!(m.contains("fig_ok") && m.contains("x range"), "{m}");
        let m = msg(ok.clone().with_y_range(lo, hi).ranges());
        assert!(m.contains("fig_ok") && m.contains("y range"), "{m}");
    }
    let outside = ok.clone().with_x_range(5.0, 6.0);
    assert!(msg(outside.ranges()).contains("fig_ok"));
    let huge = Figure::new("fig_huge", "", "", "").points(
        "",
        Colour::Fit,
        vec![-1e308, 1e308],
        vec![0.0, 1.0],
    );
    assert!(msg(huge.ranges()).contains("fig_huge"));

    for size in [
        (0, 480),
        (640, 0),
        (0, 0),
        (20, 20),
        (100_000, 100_000),
        (u32::MAX, u32::MAX),
    ] {
        let e = svg(&ok, size).unwrap_err();
        assert!(
            matches!(e, PlotError::Size { .. }) && e.to_string().contains("fig_ok"),
            "{e}"
        );
        assert!(matches!(png(&ok, size), Err(PlotError::Size { .. })));
    }
    // The smallest allowed size draws.
    assert!(png(&ok, MIN_SIZE).is_ok());
}

// --- decimation -------------------------------------------------------------

#[test]
fn decimate_keeps_bucket_extremes_ends_and_order() {
    let (x, y) = noisy(10_000);
    let buckets = 100;
    let (dx, dy) = decimate(&x, &y, buckets);
    assert!(
        dx.len() <= 4 * buckets && dx.len() >= 2 * buckets,
        "{}",
        dx.len()
    );
    assert_eq!(dx.len(), dy.len());
    assert_eq!((dx[0], dy[0]), (x[0], y[0]));
    assert_eq!((dx[dx.len() - 1], dy[dy.len() - 1]), (x[9999], y[9999]));
    assert!(dx.windows(2).all(|w| w[0] <= w[1]), "sorted by x");
    // Every kept point is an original one.
    let originals: HashSet<(u64, u64)> = x
        .iter()
        .zip(&y)
        .map(|(a, b)| (a.to_bits(), b.to_bits()))
        .collect();
    assert!(dx
        .iter()
        .zip(&dy)
        .all(|(a, b)| originals.contains(&(a.to_bits(), b.to_bits()))));
    // Each bucket's min and max survive (buckets recomputed here).
    let bucket = |v: f64| {
        ((v - x[0]) / (x[9999] - x[0]) * buckets as f64)
            .floor()
            .min(buckets as f64 - 1.0) as usize
    };
    let mut mins = vec![f64::INFINITY; buckets];
    let mut maxs = vec![f64::NEG_INFINITY; buckets];
    for (&a, &b) in x.iter().zip(&y) {
        mins[bucket(a)] = mins[bucket(a)].min(b);
        maxs[bucket(a)] = maxs[bucket(a)].max(b);
    }
    let mut kept_min = vec![f64::INFINITY; buckets];
    let mut kept_max = vec![f64::NEG_INFINITY; buckets];
    for (&a, &b) in dx.iter().zip(&dy) {
        kept_min[bucket(a)] = kept_min[bucket(a)].min(b);
        kept_max[bucket(a)] = kept_max[bucket(a)].max(b);
    }
    assert_eq!(mins, kept_min);
    assert_eq!(maxs, kept_max);
}

#[test]
fn decimate_leaves_short_or_unsuitable_input_unchanged() {
    let (x, y) = noisy(399);
    assert_eq!(
        decimate(&x, &y, 100),
        (x.clone(), y.clone()),
        "shorter than 4 * buckets"
    );
    assert_eq!(decimate(&x, &y, 0), (x.clone(), y.clone()));
    assert_eq!(decimate(&x, &y[..10], 10), (x.clone(), y[..10].to_vec()));
    let mut shuffled = x.clone();
    shuffled.swap(3, 300);
    assert_eq!(decimate(&shuffled, &y, 10), (shuffled.clone(), y.clone()));
    let same = vec![1.0; 399];
    assert_eq!(
        decimate(&same, &y, 10),
        (same.clone(), y.clone()),
        "one distinct x"
    );
    // A NaN survives as the break it draws.
    let (x, mut y) = noisy(4000);
    y[2000] = f64::NAN;
    let (dx, dy) = decimate(&x, &y, 50);
    assert!(dx.len() < 400);
    let gap = dy.iter().position(|v| v.is_nan()).expect("break kept");
    assert_eq!(dx[gap], x[2000]);
    assert!(dx[gap - 1] <= x[1999] && dx[gap + 1] >= x[2001]);
}

/// Per plot column, the top and bottom rows of pixels near `colour`.
fn column_extents(
    rgb: &[u8],
    (w, h): (u32, u32),
    colour: (u8, u8, u8),
) -> Vec<Option<(usize, usize)>> {
    let (w, h) = (w as usize, h as usize);
    let near = |i: usize| {
        let p = &rgb[i * 3..i * 3 + 3];
        (p[0] as i32 - colour.0 as i32).abs()
            + (p[1] as i32 - colour.1 as i32).abs()
            + (p[2] as i32 - colour.2 as i32).abs()
            < 40
    };
    (0..w)
        .map(|c| {
            let rows: Vec<usize> = (0..h).filter(|&r| near(r * w + c)).collect();
            rows.first().map(|&top| (top, *rows.last().unwrap()))
        })
        .collect()
}

#[test]
fn decimated_line_draws_the_same_envelope() {
    let (x, y) = noisy(30_000);
    let fig = Figure::new("fig_long", "long", "t (s)", "F (N)").line("F", Colour::Measured, x, y);
    let opts = Opts {
        decimate: false,
        ..Opts::default()
    };
    let full = render_rgb(&fig, SIZE, opts).unwrap();
    let thin = render_rgb(&fig, SIZE, Opts::default()).unwrap();
    let a = column_extents(&full, SIZE, Colour::Measured.rgb());
    let b = column_extents(&thin, SIZE, Colour::Measured.rgb());
    let drawn = a.iter().filter(|c| c.is_some()).count();
    assert!(drawn > 400, "the line spans the plot: {drawn} columns");
    let mut worst = 0usize;
    for (c, (ea, eb)) in a.iter().zip(&b).enumerate() {
        match (ea, eb) {
            (Some((t0, b0)), Some((t1, b1))) => {
                worst = worst.max(t0.abs_diff(*t1)).max(b0.abs_diff(*b1))
            }
            (None, None) => {}
            _ => panic!("column {c}: drawn in one and not the other"),
        }
    }
    // Buckets are the pixel columns: the extents agree but for the pixel
    // that rounding a wide stroke's corners may move (the stroke's
    // direction at a column's extreme differs between the two).
    assert!(worst <= 1, "envelopes differ by {worst} px");
    let exact = a
        .iter()
        .zip(&b)
        .filter(|(ea, eb)| ea.is_some() && ea == eb)
        .count();
    assert!(
        exact * 4 >= drawn * 3,
        "{exact} of {drawn} columns agree exactly"
    );
    assert_ne!(full, thin, "the two renders did draw different point sets");

    // And the SVG stays small: about four points per plot column.
    let svg = svg(&fig, SIZE).unwrap();
    let lines = polylines(&svg, &Colour::Measured.hex());
    let points: usize = lines.iter().map(Vec::len).sum();
    assert!(points <= 4 * SIZE.0 as usize, "{points} points drawn");
    assert!(svg.len() < 120_000, "{} bytes", svg.len());
}

#[test]
fn long_loops_are_drawn_pixel_exact_with_repeats_dropped() {
    // A friction loop: x not monotone, so no column decimation; the
    // points that repeat the previous pixel are dropped, nothing else.
    let n = 30_000;
    let (x, y): (Vec<f64>, Vec<f64>) = (0..n)
        .map(|i| {
            let a = i as f64 / n as f64 * 3.0 * std::f64::consts::TAU;
            let r = 1.0 + 0.02 * (i as f64 / n as f64);
            (r * a.cos(), r * a.sin() + 0.3 * (3.0 * a).sin())
        })
        .unzip();
    let fig = Figure::new("fig_loop", "loop", "v (m/s)", "F (N)")
        .line("", Colour::Simulated, x.clone(), y.clone())
        .with_x_range(-1.2, 1.2)
        .with_y_range(-1.5, 1.5);
    let svg_text = svg(&fig, SIZE).unwrap();
    let lines = polylines(&svg_text, &Colour::Simulated.hex());
    assert_eq!(lines.len(), 1);
    let drawn = &lines[0];
    assert!(drawn.len() < n / 5, "{} points drawn", drawn.len());
    let axes = Axes::read(&svg_text, (-1.2, 1.2), (-1.5, 1.5));
    let (w, h) = (axes.right - axes.left, axes.bottom - axes.top);
    let mut expected: Vec<(f64, f64)> = vec![];
    for (&a, &b) in x.iter().zip(&y) {
        let t = (a + 1.2) / 2.4;
        let u = (b + 1.5) / 3.0;
        let p = (
            axes.left + (w * t + 1e-3).floor(),
            axes.bottom + (-h * u - 1e-3).ceil(),
        );
        if expected.last() != Some(&p) {
            expected.push(p);
        }
    }
    assert_eq!(drawn, &expected);
}

#[test]
fn legend_goes_where_the_data_is_not() {
    let n = 2000;
    let (x, y): (Vec<f64>, Vec<f64>) = (0..n)
        .map(|i| {
            let a = i as f64 / n as f64 * std::f64::consts::TAU;
            (a.cos(), a.sin())
        })
        .unzip();
    let ring = Figure::new("fig_ring", "ring", "x", "y")
        .line("outer", Colour::Simulated, x.clone(), y.clone())
        .points(
            "inner",
            Colour::Measured,
            x.iter().map(|v| v * 0.8).collect::<Vec<_>>(),
            y.iter().map(|v| v * 0.8).collect::<Vec<_>>(),
        );
    let (x, y) = parabola(100);
    let rising = Figure::new("fig_rise", "rise", "x", "y")
        .line("a", Colour::Measured, x.clone(), y.clone())
        .line("b", Colour::Fit, x.clone(), x);
    for fig in [ring, rising] {
        let svg_text = svg(&fig, SIZE).unwrap();
        let legend = elements(&svg_text, "rect")
            .into_iter()
            .find(|r| r["opacity"] == "0.85")
            .expect("legend background");
        let (lx, ly) = (num(&legend, "x"), num(&legend, "y"));
        let (lw, lh) = (num(&legend, "width"), num(&legend, "height"));
        let inside = |&(px, py): &(f64, f64)| px > lx && px < lx + lw && py > ly && py < ly + lh;
        let mut data: Vec<(f64, f64)> = vec![];
        for c in [Colour::Simulated, Colour::Measured, Colour::Fit] {
            // The legend's own samples are short two-point lines.
            for line in polylines(&svg_text, &c.hex()) {
                if line.len() > 2 {
                    data.extend(line);
                }
            }
        }
        for c in elements(&svg_text, "circle") {
            data.push((num(&c, "cx"), num(&c, "cy")));
        }
        let covered: Vec<_> = data.iter().filter(|p| inside(p)).collect();
        // Only the legend's own point sample may sit inside it.
        assert!(
            covered.len() <= 1,
            "{}: {covered:?} under the legend",
            fig.id
        );
    }
}

// --- PNG ----------------------------------------------------------------------

#[test]
fn png_decodes_as_rgb8_with_background_line_and_text() {
    let (x, y) = parabola(200);
    let fig = Figure::new("fig_png", "Friction force", "t (s)", "F (N)").line(
        "F",
        Colour::Measured,
        x,
        y,
    );
    let bytes = png(&fig, SIZE).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    let decoder = ::png::Decoder::new(std::io::Cursor::new(&bytes));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!((info.width, info.height), SIZE);
    assert_eq!(info.color_type, ::png::ColorType::Rgb);
    assert_eq!(info.bit_depth, ::png::BitDepth::Eight);
    let px = |x: usize, y: usize| {
        let i = (y * info.line_size) + x * 3;
        (buf[i], buf[i + 1], buf[i + 2])
    };
    assert_eq!(px(0, 0), (255, 255, 255));
    assert_eq!(px(639, 479), (255, 255, 255));
    let m = Colour::Measured.rgb();
    let line = (0..480)
        .flat_map(|y| (0..640).map(move |x| (x, y)))
        .filter(|&(x, y)| px(x, y) == m)
        .count();
    assert!(line > 300, "{line} pixels in the Measured colour");
    // The title (black, centred at the top) was rasterised with the font.
    let dark = (0..30)
        .flat_map(|y| (100..540).map(move |x| (x, y)))
        .filter(|&(x, y)| {
            let (r, g, b) = px(x, y);
            r < 90 && g < 90 && b < 90
        });
    let dark: Vec<_> = dark.collect();
    assert!(
        dark.len() > 50,
        "{} dark pixels in the title band",
        dark.len()
    );
    let (lo, hi) = min_max(dark.iter().map(|p| p.0 as f64)).unwrap();
    assert!(
        lo > 200.0 && hi < 440.0,
        "title centred: columns {lo}..{hi}"
    );
    // And it matches the raw buffer the encoder was given.
    assert_eq!(buf, render_rgb(&fig, SIZE, Opts::default()).unwrap());
}

#[test]
fn odd_figures_draw_or_fail_cleanly() {
    let line =
        |x: Vec<f64>, y: Vec<f64>| Figure::new("fig_odd", "", "", "").line("", Colour::Fit, x, y);
    let ranges = [
        (0.0, 1e-300),
        (1e300, 1.000001e300),
        (-1e300, 1e300),
        (0.0, 5e-320),
        (-1e-9, 1e-9),
        (123456.0, 123456.001),
    ];
    for (lo, hi) in ranges {
        let fig = line(vec![lo, hi], vec![lo, hi]);
        let ranged = fig.clone().with_x_range(lo, hi).with_y_range(lo, hi);
        for f in [&fig, &ranged] {
            if let Ok(svg) = svg(f, (320, 240)) {
                assert!(svg.starts_with("<svg"));
            }
            let _ = png(f, (320, 240));
        }
    }
    // Infinities are breaks, a lone point draws nothing, data wholly
    // outside an explicit range draws nothing: none of it fails.
    let inf = line(
        vec![0.0, 1.0, 2.0, 3.0, 4.0],
        vec![1.0, f64::INFINITY, 2.0, f64::NEG_INFINITY, 3.0],
    )
    .line("lone", Colour::Other(3), vec![2.5], vec![2.5])
    .points(
        "",
        Colour::Other(1),
        vec![f64::NAN, 1.0],
        vec![1.0, f64::NAN],
    )
    .band("", Colour::Band, Vec::new(), Vec::new(), Vec::new());
    let svg_text = svg(&inf, SIZE).unwrap();
    assert_eq!(
        polylines(&svg_text, &Colour::Fit.hex()).len(),
        0,
        "no run has two points"
    );
    assert!(png(&inf, SIZE).is_ok());
    let away = line(vec![10.0, 11.0], vec![10.0, 11.0])
        .with_x_range(0.0, 1.0)
        .with_y_range(0.0, 1.0);
    assert!(polylines(&svg(&away, SIZE).unwrap(), &Colour::Fit.hex()).is_empty());
    // A segment crossing the box from far outside is cut at the box.
    let across = line(vec![-1e12, 1e12], vec![-1e12, 1e12])
        .with_x_range(0.0, 1.0)
        .with_y_range(0.0, 1.0);
    let svg_text = svg(&across, SIZE).unwrap();
    let lines = polylines(&svg_text, &Colour::Fit.hex());
    let axes = Axes::read(&svg_text, (0.0, 1.0), (0.0, 1.0));
    assert_eq!(
        lines,
        [vec![(axes.left, axes.bottom), (axes.right, axes.top)]]
    );
    // Long, odd text is escaped and does not break the layout.
    let text = Figure::new("fig_text", "<a & \"b\"> ".repeat(20), "x <m>", "")
        .line("a", Colour::Measured, vec![0.0, 1.0], vec![0.0, 1.0])
        .line("b & c", Colour::Simulated, vec![0.0, 1.0], vec![1.0, 0.0]);
    let svg_text = svg(&text, MIN_SIZE).unwrap();
    assert!(svg_text.contains("x &lt;m&gt;") && svg_text.contains("b &amp; c"));
    assert!(png(&text, MIN_SIZE).is_ok());
}

// --- heat maps and dots -----------------------------------------------------

fn hex((r, g, b): (u8, u8, u8)) -> String {
    format!("#{r:02X}{g:02X}{b:02X}")
}

/// A 3×2 map: values 0…4 and one NaN cell.
fn heat_figure() -> Figure {
    let (mut x, mut y, mut z) = (vec![], vec![], vec![]);
    for (i, xv) in [1.0, 2.0, 3.0].into_iter().enumerate() {
        for (j, yv) in [10.0, 20.0].into_iter().enumerate() {
            x.push(xv);
            y.push(yv);
            z.push(if (i, j) == (1, 1) {
                f64::NAN
            } else {
                (2 * i + j) as f64 * 0.8
            });
        }
    }
    let scale = ColourScale::over("λ1", &z);
    Figure::new("heat", "map", "alpha1", "beta2")
        .push(Series {
            label: String::new(),
            kind: SeriesKind::Heat {
                z,
                cell: (1.0, 10.0),
                scale,
            },
            colour: Colour::Measured,
            x,
            y,
        })
        .with_x_range(0.5, 3.5)
        .with_y_range(5.0, 25.0)
}

#[test]
fn a_heat_map_fills_each_cell_with_its_colour_and_marks_nan() {
    let fig = heat_figure();
    let svg = svg(&fig, SIZE).unwrap();
    let rects = elements(&svg, "rect");
    let SeriesKind::Heat { z, scale, .. } = &fig.series[0].kind else {
        unreachable!()
    };
    // Each finite cell: one rect of its value's colour (the values are
    // distinct, so the colours are).
    for &v in z.iter().filter(|v| v.is_finite()) {
        let want = hex(scale.colour(v));
        // A third of the x range and half the y range: the cell size
        // (the bar's steps are 20 px wide and a few high).
        let cells: Vec<_> = rects
            .iter()
            .filter(|r| r["fill"] == want && num(r, "width") > 100.0 && num(r, "height") > 100.0)
            .collect();
        assert_eq!(cells.len(), 1, "value {v} ({want})");
    }
    // The lowest value takes the scale's first colour, the highest its last.
    assert_eq!(scale.colour(0.0), heat::viridis(0.0));
    assert_eq!(scale.colour(4.0), heat::viridis(1.0));
    // The NaN cell and the key below the bar: grey, each with a × of two
    // strokes.
    let nan = hex(heat::NAN_FILL);
    assert_eq!(rects.iter().filter(|r| r["fill"] == nan).count(), 2);
    assert_eq!(polylines(&svg, &hex(heat::NAN_MARK)).len(), 4);
    // The colour bar: 128 steps from the first colour to the last, tick
    // labels spanning the range, the label and the NaN key's text.
    let first = hex(heat::viridis(0.5 / 128.0));
    let last = hex(heat::viridis(127.5 / 128.0));
    assert!(rects.iter().any(|r| r["fill"] == first));
    assert!(rects.iter().any(|r| r["fill"] == last));
    let words: Vec<String> = texts(&svg).into_iter().map(|(_, t)| t).collect();
    for w in ["λ1", "NaN", "0", "4"] {
        assert!(words.iter().any(|t| t == w), "{w} in {words:?}");
    }
    // The PNG has the cells' colours too.
    let bytes = png(&fig, SIZE).unwrap();
    let decoder = ::png::Decoder::new(std::io::Cursor::new(&bytes));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    reader.next_frame(&mut buf).unwrap();
    let want = heat::viridis(1.0);
    let hits = buf.chunks(3).filter(|p| (p[0], p[1], p[2]) == want).count();
    assert!(hits > 1000, "{hits} pixels of the highest value's colour");
}

#[test]
fn a_heat_map_with_mismatched_values_is_an_error() {
    let mut fig = heat_figure();
    if let SeriesKind::Heat { z, .. } = &mut fig.series[0].kind {
        z.pop();
    }
    let e = svg(&fig, SIZE).unwrap_err();
    assert!(
        matches!(
            e,
            PlotError::HeatLength {
                cells: 6,
                values: 5,
                ..
            }
        ),
        "{e}"
    );
}

#[test]
fn dots_draw_one_small_circle_per_pixel() {
    // 1000 points on 100 distinct positions: one dot per position.
    let x: Vec<f64> = (0..1000).map(|i| f64::from(i % 100)).collect();
    let y: Vec<f64> = x.iter().map(|v| v.sin()).collect();
    let mut fig = Figure::new("dots", "", "a", "b");
    fig.series.push(Series {
        label: String::new(),
        kind: SeriesKind::Dots,
        colour: Colour::Measured,
        x,
        y,
    });
    let svg = svg(&fig, SIZE).unwrap();
    let dots: Vec<_> = elements(&svg, "circle");
    assert_eq!(dots.len(), 100);
    assert!(dots.iter().all(|c| c["r"] == "1"));
}
