//! Drawing grasp rectangles on an image, so a person can check the angle convention by eye: the
//! jaws (the two sides across the opening axis, corner1 -> corner2 and corner3 -> corner0) in
//! red, the opening axis through the centre in blue, the other two sides in thin green.
use grasp_core::{GraspRect, Point};
use ndarray::Array3;

pub const JAW_RGB: [u8; 3] = [230, 20, 20];
pub const OPENING_AXIS_RGB: [u8; 3] = [20, 60, 255];
pub const SIDE_RGB: [u8; 3] = [20, 200, 40];
pub const NEGATIVE_RGB: [u8; 3] = [255, 0, 255];

fn plot(img: &mut Array3<u8>, x: i64, y: i64, color: [u8; 3]) {
    let (rows, cols, _) = img.dim();
    if x >= 0 && y >= 0 && (x as usize) < cols && (y as usize) < rows {
        for k in 0..3 {
            img[(y as usize, x as usize, k)] = color[k];
        }
    }
}

/// A line of `thickness` pixels (a square brush along the segment).
pub fn draw_line(img: &mut Array3<u8>, a: Point, b: Point, color: [u8; 3], thickness: usize) {
    let steps = ((b.x - a.x).abs().max((b.y - a.y).abs()).ceil() as usize).clamp(1, 100_000);
    let r = thickness.saturating_sub(1) as i64 / 2;
    let extra = i64::from(thickness % 2 == 0);
    for s in 0..=steps {
        let t = s as f64 / steps as f64;
        let (x, y) = ((a.x + t * (b.x - a.x)).round() as i64, (a.y + t * (b.y - a.y)).round() as i64);
        for dy in -r..=r + extra {
            for dx in -r..=r + extra {
                plot(img, x + dx, y + dy, color);
            }
        }
    }
}

/// Draws a positive rectangle (jaws red, opening axis blue, sides green).
pub fn draw_grasp(img: &mut Array3<u8>, r: &GraspRect) {
    let c = r.corners();
    draw_line(img, c[0], c[1], SIDE_RGB, 1);
    draw_line(img, c[2], c[3], SIDE_RGB, 1);
    let u = r.opening_dir();
    let h = r.length_px / 2.0;
    draw_line(
        img,
        Point::new(r.x - h * u.x, r.y - h * u.y),
        Point::new(r.x + h * u.x, r.y + h * u.y),
        OPENING_AXIS_RGB,
        1,
    );
    draw_line(img, c[1], c[2], JAW_RGB, 2);
    draw_line(img, c[3], c[0], JAW_RGB, 2);
}

/// Draws a negative rectangle's outline in magenta.
pub fn draw_negative(img: &mut Array3<u8>, r: &GraspRect) {
    let c = r.corners();
    for i in 0..4 {
        draw_line(img, c[i], c[(i + 1) % 4], NEGATIVE_RGB, 1);
    }
}
