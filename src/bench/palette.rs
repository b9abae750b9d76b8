//! The colours and runner shapes of the benchmarks' worlds: the authors' (the defaults) and
//! this project's before them (one `bench:` line away, docs/simulator.md), and the names
//! reports give the tasks they colour.
//!
//! Colours are albedos, linear RGB in [0, 1]; the renderer lights them (`sim::RayCaster`).

use crate::sim::{ObjectShape, Rgb};

/// The LF ground colours of the authors' world (colored_line_following.sdf:40-52): red,
/// green, blue, yellow, each lighting only its own channels.
pub const PURE_GROUNDS: [Rgb; 4] = [[1.0, 0.0, 0.0], [0.0, 0.5, 0.0], [0.0, 0.0, 1.0], [1.0, 1.0, 0.0]];

/// The shaded ground colours this project used before the authors' pure ones (each shows
/// the line in every channel, so one colour-blind line detector solves all four tasks):
/// `bench: {lf: {ground_colors: ...}}` brings them back.
pub const SHADED_GROUNDS: [Rgb; 4] = [[0.80, 0.15, 0.12], [0.15, 0.65, 0.20], [0.15, 0.25, 0.80], [0.85, 0.80, 0.15]];

/// PO's cube albedos of PO1..PO4 in the authors' world: red, blue, green, yellow
/// (models/po_models/*/model.sdf; docs/simulator.md).
pub const PO_COLORS: [Rgb; 4] = [[0.8, 0.1, 0.1], [0.1, 0.1, 0.8], [0.1, 0.8, 0.1], [0.8, 0.8, 0.1]];

/// PO's cube colours before the authors' (until 2026-12-17; the scale-check pipelines'
/// first four).
pub const PO_COLORS_BEFORE: [Rgb; 4] = [[0.85, 0.12, 0.10], [0.12, 0.20, 0.85], [0.12, 0.75, 0.15], [0.85, 0.80, 0.10]];

/// RP's runner albedos of RP1..RP4 in the authors' world: red, green, blue, yellow
/// (models/cr_models/*_runner_robot/model.sdf:676-703).
pub const RP_COLORS: [Rgb; 4] = [[1.0, 0.1, 0.1], [0.1, 1.0, 0.1], [0.1, 0.1, 1.0], [1.0, 1.0, 0.1]];

/// RP's runner colours before the authors' (until 2026-12-17).
pub const RP_COLORS_BEFORE: [Rgb; 4] = [[0.85, 0.12, 0.10], [0.12, 0.75, 0.15], [0.12, 0.20, 0.85], [0.85, 0.80, 0.10]];

/// RP's runner shapes of RP1..RP4 in the authors' world (models/cr_models/*_runner_robot/
/// model.sdf:676-703): a 0.2 m cube; a capsule of radius 0.1 and length 0.2 (0.4 m tall);
/// a sphere of radius 0.1; a cylinder of radius 0.1 and length 0.2.
pub const RP_SHAPES: [ObjectShape; 4] = [
    ObjectShape::Cube { size: 0.2 },
    ObjectShape::Capsule { radius: 0.1, half_height: 0.1 },
    ObjectShape::Sphere { radius: 0.1 },
    ObjectShape::Cylinder { radius: 0.1, half_height: 0.1 },
];

/// RP's runner shapes before the authors' (until 2026-12-17): the old `runner_size` s =
/// 0.2 made a cube of side s, a capsule of radius 0.4·s and shaft 0.6·s, a sphere of
/// diameter s and a cylinder of radius 0.45·s and height s.
pub const RP_SHAPES_BEFORE: [ObjectShape; 4] = [
    ObjectShape::Cube { size: 0.2 },
    ObjectShape::Capsule { radius: 0.08, half_height: 0.06 },
    ObjectShape::Sphere { radius: 0.1 },
    ObjectShape::Cylinder { radius: 0.09, half_height: 0.1 },
];

/// The gray of PO's and RP's floor before the authors' 0.3 (until 2026-12-17).
pub const FLOOR_GRAY_BEFORE: f32 = 0.55;

/// The sky colour before the authors' 0.7 gray (until 2026-12-17).
pub const SKY_BEFORE: Rgb = [0.78, 0.80, 0.84];

/// Every palette with the names of its colours, for [`colour_name`].
const NAMED: [(&[Rgb; 4], [&str; 4]); 6] = [
    (&PURE_GROUNDS, ["red", "green", "blue", "yellow"]),
    (&SHADED_GROUNDS, ["red", "green", "blue", "yellow"]),
    (&PO_COLORS, ["red", "blue", "green", "yellow"]),
    (&PO_COLORS_BEFORE, ["red", "blue", "green", "yellow"]),
    (&RP_COLORS, ["red", "green", "blue", "yellow"]),
    (&RP_COLORS_BEFORE, ["red", "green", "blue", "yellow"]),
];

/// What a person calls colour `c`: the name of a colour of one of the palettes above (the
/// task names of reports follow the colours, in whatever order a pipeline lists them), else
/// `rgb(r, g, b)`.
pub fn colour_name(c: &Rgb) -> String {
    NAMED
        .iter()
        .find_map(|(palette, names)| palette.iter().position(|p| p == c).map(|i| names[i].to_string()))
        .unwrap_or_else(|| format!("rgb({}, {}, {})", c[0], c[1], c[2]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colours_are_named_by_their_palette_and_others_by_their_values() {
        assert_eq!(colour_name(&PO_COLORS[1]), "blue");
        assert_eq!(colour_name(&RP_COLORS[1]), "green");
        assert_eq!(colour_name(&PURE_GROUNDS[3]), "yellow");
        assert_eq!(colour_name(&PO_COLORS_BEFORE[2]), "green");
        assert_eq!(colour_name(&[0.5, 0.25, 1.0]), "rgb(0.5, 0.25, 1)");
    }
}
