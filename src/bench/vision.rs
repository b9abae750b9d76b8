//! What the benchmarks compute from an image: LF's left line edge, PO/RP's object pixels.

/// HSV saturation of an RGB pixel: (max − min) / max, 0 for black.
#[inline]
pub fn saturation(p: &[f32]) -> f32 {
    let max = p[0].max(p[1]).max(p[2]);
    let min = p[0].min(p[1]).min(p[2]);
    if max <= 0.0 { 0.0 } else { (max - min) / max }
}

/// Where a pixel's column lies when PO/RP average the object's columns into μx.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ObjectColumn {
    /// Its index 0..W−1 (the authors': `cog_x` of the integer column grid against c = W/2 = 10,
    /// PushingObjects.py:121-125, CatchingRobot.py:165-167; the paper's "A = 1 − |μx − 10|"
    /// reads the same way). A centred object has μx = (W − 1)/2, so A = 0.95 on 20 columns.
    Index,
    /// Its centre, index + 0.5 (this project before 2026-12-24): a centred object has μx = W/2
    /// and A = 1.
    Centre,
}

impl ObjectColumn {
    fn offset(self) -> f32 {
        match self {
            ObjectColumn::Index => 0.0,
            ObjectColumn::Centre => 0.5,
        }
    }
}

/// Object pixels of an HWC RGB image: those with saturation above `threshold` (the ground,
/// sky and lines are unsaturated). Returns their count and mean column, each pixel's column
/// taken as `column` says.
pub fn object_pixels(img: &[f32], width: usize, threshold: f32, column: ObjectColumn) -> (usize, f32) {
    let mut count = 0usize;
    let mut sum = 0.0f32;
    let offset = column.offset();
    for (k, p) in img.chunks_exact(3).enumerate() {
        if saturation(p) > threshold {
            count += 1;
            sum += (k % width) as f32 + offset;
        }
    }
    (count, if count > 0 { sum / count as f32 } else { 0.0 })
}

/// PO/RP's approach term A = 1 − |μx − W/2| / (W/2) (0 when no object pixel is seen).
pub fn approach_term(count: usize, mean_col: f32, width: usize) -> f32 {
    if count == 0 {
        return 0.0;
    }
    let half = width as f32 * 0.5;
    1.0 - (mean_col - half).abs() / half
}

/// LF's left line edge: in each row of an HWC RGB image, the column of the first pixel
/// from the left whose gray value (mean of R, G, B) is below `black`; the mean over the
/// rows that have one, or `None` when no row shows the line.
pub fn left_edge(rows: &[f32], width: usize, black: f32) -> Option<f32> {
    let mut sum = 0.0f32;
    let mut n = 0usize;
    for row in rows.chunks_exact(width * 3) {
        if let Some(c) = row.chunks_exact(3).position(|p| (p[0] + p[1] + p[2]) / 3.0 < black) {
            sum += c as f32;
            n += 1;
        }
    }
    (n > 0).then(|| sum / n as f32)
}

/// LF's reward of a left edge at column `d` of an image `width` wide: 1 − |d − W/2| / (W/2).
pub fn line_reward(d: f32, width: usize) -> f32 {
    let half = width as f32 * 0.5;
    1.0 - (d - half).abs() / half
}

#[cfg(test)]
mod tests {
    use super::*;

    fn image(width: usize, rows: usize, f: impl Fn(usize, usize) -> [f32; 3]) -> Vec<f32> {
        let mut v = Vec::new();
        for i in 0..rows {
            for j in 0..width {
                v.extend_from_slice(&f(i, j));
            }
        }
        v
    }

    #[test]
    fn left_edge_finds_the_first_black_column_and_none_without_line() {
        let img = image(100, 4, |_, j| if (50..60).contains(&j) { [0.02; 3] } else { [0.8, 0.1, 0.1] });
        assert_eq!(left_edge(&img, 100, 0.1), Some(50.0));
        assert_eq!(line_reward(50.0, 100), 1.0);
        let blank = image(100, 4, |_, _| [0.1, 0.1, 0.8]);
        assert_eq!(left_edge(&blank, 100, 0.1), None);
    }

    #[test]
    fn object_pixels_are_the_saturated_ones() {
        let img = image(20, 20, |i, j| if i < 5 && (8..12).contains(&j) { [0.8, 0.1, 0.1] } else { [0.5; 3] });
        let (n, mu) = object_pixels(&img, 20, 0.3, ObjectColumn::Centre);
        assert_eq!(n, 20);
        assert!((mu - 10.0).abs() < 1e-6);
        assert!((approach_term(n, mu, 20) - 1.0).abs() < 1e-6);
        // the authors' index columns: the same centred object is half a column left
        let (n, mu) = object_pixels(&img, 20, 0.3, ObjectColumn::Index);
        assert_eq!((n, mu), (20, 9.5));
        assert!((approach_term(n, mu, 20) - 0.95).abs() < 1e-6);
        assert_eq!(approach_term(0, 0.0, 20), 0.0);
    }
}
