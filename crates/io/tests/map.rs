//! Map loading: hand-made fixtures of every mode, both PGM kinds and PNG, the real maps, and
//! every malformed input.

use std::path::Path;

use person_search_core::grid::{Occupancy, Point};
use person_search_io::map::{MapError, MapMode, load_map};

use crate::util::{fixtures, shared_data};

use Occupancy::{Free as F, Occupied as O, Unknown as U};

/// Cells of a loaded map, rows from the top (as in the image) for easy comparison.
fn rows(path: &Path) -> (Vec<Vec<Occupancy>>, Vec<Vec<i8>>) {
    let m = load_map(path).unwrap();
    let g = *m.grid.geometry();
    let mut cells = Vec::new();
    let mut values = Vec::new();
    for j in (0..g.height()).rev() {
        cells.push((0..g.width()).map(|i| m.grid.get(i, j)).collect());
        values.push(
            (0..g.width())
                .map(|i| m.grid.values()[g.index(i, j)])
                .collect(),
        );
    }
    (cells, values)
}

// Fixture pixels, top row first: [0 0 0 0] [254 205 100 255] [255 254 220 180].

#[test]
fn trinary_p2_and_p5() {
    let want = vec![vec![O, O, O, O], vec![F, U, U, F], vec![F, F, F, U]];
    let wantv = vec![
        vec![100, 100, 100, 100],
        vec![0, -1, -1, 0],
        vec![0, 0, 0, -1],
    ];
    for f in ["room_p2.yaml", "room_p5.yaml"] {
        let (c, v) = rows(&fixtures().join(f));
        assert_eq!(c, want, "{f}");
        assert_eq!(v, wantv, "{f}");
    }
    let m = load_map(&fixtures().join("room_p5.yaml")).unwrap();
    assert_eq!(m.meta.mode, MapMode::Trinary);
    assert!(!m.meta.negate);
    assert_eq!(m.meta.origin, [1.0, -2.0, 0.0]);
    let c = m.grid.counts();
    assert_eq!((c.free, c.occupied, c.unknown), (5, 4, 3));
    assert!((m.grid.free_area_m2() - 1.25).abs() < 1e-12);
    // Geometry: origin is the lower-left corner of the bottom-left pixel.
    let g = m.grid.geometry();
    assert_eq!(g.cell_of(Point::new(1.1, -1.9)), Some((0, 0)));
    assert_eq!(m.grid.at(Point::new(1.1, -0.6)), O); // top-left pixel
    assert_eq!(m.grid.at(Point::new(2.9, -1.9)), U); // bottom-right pixel (180)
}

#[test]
fn negate() {
    let (c, _) = rows(&fixtures().join("room_negate.yaml"));
    assert_eq!(
        c,
        vec![vec![F, F, F, F], vec![O, O, U, O], vec![O, O, O, O]]
    );
}

#[test]
fn scale_mode() {
    let (c, v) = rows(&fixtures().join("room_scale.yaml"));
    assert_eq!(
        v,
        vec![
            vec![100, 100, 100, 100],
            vec![0, 0, 91, 0],
            vec![0, 0, 0, 22]
        ]
    );
    assert_eq!(
        c,
        vec![vec![O, O, O, O], vec![F, F, U, F], vec![F, F, F, U]]
    );
}

#[test]
fn raw_mode() {
    let (c, v) = rows(&fixtures().join("room_raw.yaml"));
    assert_eq!(
        v,
        vec![
            vec![0, 0, 0, 0],
            vec![-1, -1, 100, -1],
            vec![-1, -1, -1, -1]
        ]
    );
    assert_eq!(
        c,
        vec![vec![F, F, F, F], vec![U, U, O, U], vec![U, U, U, U]]
    );
}

#[test]
#[expect(
    clippy::approx_constant,
    reason = "the Stata map's origin yaw is literally 3.14"
)]
fn rotated_origin_round_trip() {
    let m = load_map(&fixtures().join("room_rotated.yaml")).unwrap();
    let g = m.grid.geometry();
    assert_eq!(g.origin(), [25.9, 48.5, 3.14]);
    assert!((g.resolution() - 0.0504).abs() < 1e-15);
    for j in 0..g.height() {
        for i in 0..g.width() {
            let p = g.cell_centre(i, j);
            assert_eq!(g.cell_of(p), Some((i, j)));
        }
    }
    // Rotated by ~π, cell (0, 0) lies just below-left of the origin.
    let c = g.cell_centre(0, 0);
    assert!((c.x - (25.9 - 0.0252)).abs() < 1e-3 && (c.y - (48.5 - 0.0252)).abs() < 1e-3);
    let (cells, _) = rows(&fixtures().join("room_rotated.yaml"));
    assert_eq!(cells[0], vec![O, O, O, O]);
}

fn write_png(path: &Path, w: u32, h: u32, colour: png::ColorType, data: &[u8]) {
    let file = std::fs::File::create(path).unwrap();
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), w, h);
    enc.set_color(colour);
    enc.set_depth(png::BitDepth::Eight);
    enc.write_header().unwrap().write_image_data(data).unwrap();
}

fn yaml(dir: &Path, name: &str, image: &str, extra: &str) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::write(
        &p,
        format!(
            "image: {image}\nresolution: 0.1\norigin: [0, 0, 0]\nnegate: 0\n\
             occupied_thresh: 0.65\nfree_thresh: 0.196\n{extra}"
        ),
    )
    .unwrap();
    p
}

#[test]
fn png_grey_rgb_rgba() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write_png(
        &d.join("g.png"),
        3,
        1,
        png::ColorType::Grayscale,
        &[0, 205, 254],
    );
    // RGB averaged: (0+0+30)/3 = 10 -> occupied; (254,254,254) free; (255, 0, 200) mean 151.67
    // -> occ 0.405 unknown.
    write_png(
        &d.join("rgb.png"),
        3,
        1,
        png::ColorType::Rgb,
        &[0, 0, 30, 254, 254, 254, 255, 0, 200],
    );
    // RGBA: in trinary mode alpha is averaged in; in scale mode non-opaque is unknown.
    write_png(
        &d.join("rgba.png"),
        2,
        1,
        png::ColorType::Rgba,
        &[254, 254, 254, 255, 254, 254, 254, 0],
    );
    let (c, _) = rows(&yaml(d, "g.yaml", "g.png", ""));
    assert_eq!(c, vec![vec![O, U, F]]);
    let (c, _) = rows(&yaml(d, "rgb.yaml", "rgb.png", ""));
    assert_eq!(c, vec![vec![O, F, U]]);
    // Trinary: (254·3 + 255)/4 = 254.25 free; (254·3 + 0)/4 = 190.5 -> occ 0.253 unknown.
    let (c, _) = rows(&yaml(d, "rgba.yaml", "rgba.png", ""));
    assert_eq!(c, vec![vec![F, U]]);
    let (c, v) = rows(&yaml(d, "rgba_s.yaml", "rgba.png", "mode: scale\n"));
    assert_eq!(c, vec![vec![F, U]]);
    assert_eq!(v, vec![vec![0, -1]]);
}

/// One malformed input and a piece of the message it must produce.
struct Bad {
    name: &'static str,
    yaml: &'static str,
    image: Option<&'static [u8]>,
    message: &'static [&'static str],
}

const GOOD_PGM: &[u8] = b"P5\n2 2\n255\n\x00\xfe\xfe\xfe";

#[test]
fn malformed_inputs_give_one_clear_error() {
    let base = "image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n";
    let cases = [
        Bad {
            name: "missing image",
            yaml: "resolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
            image: None,
            message: &["missing key `image`"],
        },
        Bad {
            name: "missing resolution",
            yaml: "image: m.pgm\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
            image: Some(GOOD_PGM),
            message: &["missing key `resolution`"],
        },
        Bad {
            name: "missing origin",
            yaml: "image: m.pgm\nresolution: 0.05\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
            image: Some(GOOD_PGM),
            message: &["missing key `origin`"],
        },
        Bad {
            name: "missing negate",
            yaml: "image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
            image: Some(GOOD_PGM),
            message: &["missing key `negate`"],
        },
        Bad {
            name: "missing occupied_thresh",
            yaml: "image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\nfree_thresh: 0.196\n",
            image: Some(GOOD_PGM),
            message: &["missing key `occupied_thresh`"],
        },
        Bad {
            name: "missing free_thresh",
            yaml: "image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\n",
            image: Some(GOOD_PGM),
            message: &["missing key `free_thresh`"],
        },
        Bad {
            name: "resolution text",
            yaml: "image: m.pgm\nresolution: fine\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
            image: Some(GOOD_PGM),
            message: &["key `resolution`", "metres per pixel in", "\"fine\""],
        },
        Bad {
            name: "negative resolution",
            yaml: "image: m.pgm\nresolution: -0.05\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
            image: Some(GOOD_PGM),
            message: &["key `resolution`", "-0.05"],
        },
        Bad {
            name: "zero resolution",
            yaml: "image: m.pgm\nresolution: 0\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
            image: Some(GOOD_PGM),
            message: &["key `resolution`"],
        },
        Bad {
            name: "origin two numbers",
            yaml: "image: m.pgm\nresolution: 0.05\norigin: [0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
            image: Some(GOOD_PGM),
            message: &["key `origin`", "three numbers", "2 items"],
        },
        Bad {
            name: "origin text item",
            yaml: "image: m.pgm\nresolution: 0.05\norigin: [0, a, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
            image: Some(GOOD_PGM),
            message: &["key `origin`", "position 2"],
        },
        Bad {
            name: "origin scalar",
            yaml: "image: m.pgm\nresolution: 0.05\norigin: 3\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
            image: Some(GOOD_PGM),
            message: &["key `origin`"],
        },
        Bad {
            name: "negate 2",
            yaml: "image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 2\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
            image: Some(GOOD_PGM),
            message: &["key `negate`"],
        },
        Bad {
            name: "thresholds out of order",
            yaml: "image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.2\nfree_thresh: 0.6\n",
            image: Some(GOOD_PGM),
            message: &["key `free_thresh`", "below occupied_thresh"],
        },
        Bad {
            name: "threshold above 1",
            yaml: "image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 1.5\nfree_thresh: 0.196\n",
            image: Some(GOOD_PGM),
            message: &["key `occupied_thresh`", "[0, 1]"],
        },
        Bad {
            name: "threshold text",
            yaml: "image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: high\nfree_thresh: 0.196\n",
            image: Some(GOOD_PGM),
            message: &["key `occupied_thresh`"],
        },
        Bad {
            name: "unknown mode",
            yaml: "image: m.pgm\nmode: fuzzy\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
            image: Some(GOOD_PGM),
            message: &["key `mode`", "fuzzy"],
        },
        Bad {
            name: "image a number",
            yaml: "image: 7\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
            image: None,
            message: &["key `image`"],
        },
        Bad {
            name: "not a mapping",
            yaml: "- a\n- b\n",
            image: None,
            message: &["expected a mapping"],
        },
        Bad {
            // A long non-YAML text (a CSV given by mistake) is quoted only in part.
            name: "a CSV file",
            yaml: "t,x,y,yaw 28800,25.525,9.525,1.5708 28800.1,25.525,9.575,1.5708 28800.2,25.525,9.625,1.5708\n",
            image: None,
            message: &["expected a mapping", "characters)"],
        },
        Bad {
            name: "syntax",
            yaml: "image: [unclosed\n",
            image: None,
            message: &["not valid YAML"],
        },
        Bad {
            name: "empty yaml",
            yaml: "",
            image: None,
            message: &["no YAML document"],
        },
        Bad {
            name: "missing image file",
            yaml: base,
            image: None,
            message: &["image", "m.pgm", "cannot read"],
        },
        Bad {
            name: "truncated pgm",
            yaml: base,
            image: Some(b"P5\n2 2\n255\n\x00\xfe"),
            message: &["m.pgm", "truncated", "expected 4 bytes"],
        },
        Bad {
            name: "pgm too long",
            yaml: base,
            image: Some(b"P5\n2 2\n255\n\x00\xfe\xfe\xfe\xfe"),
            message: &["m.pgm", "1 bytes more"],
        },
        Bad {
            name: "16-bit pgm",
            yaml: base,
            image: Some(b"P5\n2 2\n65535\n\x00\x00\x00\x00\x00\x00\x00\x00"),
            message: &["m.pgm", "16-bit"],
        },
        Bad {
            name: "truncated header",
            yaml: base,
            image: Some(b"P5\n2"),
            message: &["m.pgm", "header is truncated"],
        },
        Bad {
            name: "zero size",
            yaml: base,
            image: Some(b"P5\n0 0\n255\n"),
            message: &["m.pgm", "empty"],
        },
        Bad {
            name: "empty image",
            yaml: base,
            image: Some(b""),
            message: &["m.pgm", "empty"],
        },
        Bad {
            name: "not an image",
            yaml: base,
            image: Some(b"hello"),
            message: &["m.pgm", "not a PGM"],
        },
        Bad {
            name: "corrupt png",
            yaml: base,
            image: Some(b"\x89PNG\r\n\x1a\nxxxx"),
            message: &["m.pgm", "PNG"],
        },
    ];
    for case in &cases {
        let dir = tempfile::tempdir().unwrap();
        let y = dir.path().join("m.yaml");
        std::fs::write(&y, case.yaml).unwrap();
        if let Some(img) = case.image {
            std::fs::write(dir.path().join("m.pgm"), img).unwrap();
        }
        let err = load_map(&y).expect_err(case.name);
        let msg = err.to_string();
        assert!(
            msg.contains("m.yaml"),
            "{}: message does not name the file: {msg}",
            case.name
        );
        for part in case.message {
            assert!(msg.contains(part), "{}: {msg:?} lacks {part:?}", case.name);
        }
        assert_eq!(
            msg.lines().count(),
            1,
            "{}: one line expected: {msg}",
            case.name
        );
    }
    // A file that does not exist at all.
    let err = load_map(Path::new("/nonexistent/map.yaml")).unwrap_err();
    assert!(matches!(err, MapError::Io { .. }));
    assert!(err.to_string().contains("/nonexistent/map.yaml"));
}

#[test]
fn write_then_load_round_trip() {
    let m = load_map(&fixtures().join("room_rotated.yaml")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let y = person_search_io::map::write_map(dir.path(), "copy", &m.grid).unwrap();
    let back = load_map(&y).unwrap();
    assert_eq!(back.grid.cells(), m.grid.cells());
    assert_eq!(back.grid.geometry(), m.grid.geometry());
}

/// (file, width, height, resolution, origin, free, occupied, unknown)
type Expect = (
    &'static str,
    usize,
    usize,
    f64,
    [f64; 3],
    usize,
    usize,
    usize,
);

#[test]
fn real_maps_load_with_their_documented_sizes() {
    let Some(data) = shared_data("real_maps_load_with_their_documented_sizes") else {
        return;
    };
    // Sizes and origins from each folder's README; counts checked against its percentages
    // (ATC 96.3 % free / 3.7 % occupied, building 31 96 % / 3.9 %, willow ~0.15 % occupied).
    let expect: [Expect; 7] = [
        (
            "atc_copa_map/atc_map.yaml",
            2800,
            1200,
            0.05,
            [-60.0, -40.0, 0.0],
            3_234_016,
            125_958,
            26,
        ),
        (
            "atc_copa_map/atc_map_pgm.yaml",
            2800,
            1200,
            0.05,
            [-60.0, -40.0, 0.0],
            3_234_016,
            125_958,
            26,
        ),
        (
            "mit_racecar_maps/building_31.yaml",
            693,
            648,
            0.05,
            [-26.0, -11.0, 0.0],
            431_063,
            17_553,
            448,
        ),
        (
            "mit_racecar_maps/building_31_pgm.yaml",
            693,
            648,
            0.05,
            [-26.0, -11.0, 0.0],
            431_063,
            17_553,
            448,
        ),
        (
            "willow_garage_map/willow-2010-02-18-0.10.yaml",
            566,
            608,
            0.1,
            [0.0, 0.0, 0.0],
            109_207,
            544,
            234_377,
        ),
        (
            "eth_ucy/eth/map_world.yaml",
            280,
            240,
            0.1,
            [-11.0, -7.0, 0.0],
            53_261,
            1_199,
            12_740,
        ),
        (
            "eth_ucy/hotel/map_world.yaml",
            150,
            220,
            0.1,
            [-7.0, -14.0, 0.0],
            15_838,
            248,
            16_914,
        ),
    ];
    for (file, w, h, res, origin, free, occ, unk) in expect {
        let m = load_map(&data.join(file)).unwrap();
        let g = m.grid.geometry();
        assert_eq!((g.width(), g.height()), (w, h), "{file}");
        assert_eq!(g.resolution(), res, "{file}");
        assert_eq!(g.origin(), origin, "{file}");
        let c = m.grid.counts();
        assert_eq!((c.free, c.occupied, c.unknown), (free, occ, unk), "{file}");
    }
    // Percentages in the READMEs.
    let atc = load_map(&data.join("atc_copa_map/atc_map.yaml")).unwrap();
    let n = 2800.0 * 1200.0;
    assert!((atc.grid.counts().free as f64 / n - 0.963).abs() < 0.001);
    // The PNG and PGM copies hold the same pixels.
    let b = load_map(&data.join("mit_racecar_maps/building_31.yaml")).unwrap();
    let bp = load_map(&data.join("mit_racecar_maps/building_31_pgm.yaml")).unwrap();
    assert_eq!(b.grid.cells(), bp.grid.cells());
}
