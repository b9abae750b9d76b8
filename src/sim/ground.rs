//! Procedural ground textures: a coloured plane, a black circle line (LF), a black arena
//! border (RP). The renderer intersects rays with the plane y = 0 analytically.

/// A linear RGB colour, each channel in [0, 1].
pub type Rgb = [f32; 3];

/// What the ground plane looks like.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Ground {
    /// A plane of one colour.
    Plain {
        /// The plane's colour.
        color: Rgb,
    },
    /// A plane with a black circle line centred at the origin (line following).
    CircleLine {
        /// The plane's colour.
        color: Rgb,
        /// The line's colour.
        line: Rgb,
        /// Radius of the line's centre (m).
        radius: f32,
        /// Width of the line (m).
        width: f32,
    },
    /// A plane with a black square border centred at the origin (robot pursuit).
    Arena {
        /// The plane's colour.
        color: Rgb,
        /// The border's colour.
        line: Rgb,
        /// Half the side of the arena, measured to the outer edge of the border (m).
        half_size: f32,
        /// Width of the border line, drawn inside the arena (m).
        border: f32,
    },
}

impl Ground {
    /// The colour of ground point `(x, y)` (planar coordinates).
    #[inline]
    pub fn color_at(&self, x: f32, y: f32) -> Rgb {
        match *self {
            Ground::Plain { color } => color,
            Ground::CircleLine { color, line, radius, width } => {
                let r = (x * x + y * y).sqrt();
                if (r - radius).abs() <= width * 0.5 { line } else { color }
            }
            Ground::Arena { color, line, half_size, border } => {
                let m = x.abs().max(y.abs());
                if m <= half_size && m >= half_size - border { line } else { color }
            }
        }
    }
}
