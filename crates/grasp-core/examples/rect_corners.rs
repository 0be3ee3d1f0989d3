//! A grasp rectangle, its corners in Cornell order, and the transforms training uses.
//!
//! `cargo run -p grasp-core --example rect_corners`
use grasp_core::{GraspRect, Point};

fn main() {
    let r = GraspRect::new(120.0, 90.0, 35f64.to_radians(), 60.0, 20.0);
    println!("rect: {r:?}");
    for (i, c) in r.corners().iter().enumerate() {
        println!("corner {i}: x = {:7.2}, y = {:7.2}", c.x, c.y);
    }
    let back = GraspRect::from_corners(&r.corners());
    println!("from its corners: theta = {:.4} rad (was {:.4})", back.theta, r.theta);
    let turned = r.rotated(90f64.to_radians(), Point::new(112.0, 112.0));
    println!("turned 90 degrees about (112, 112): {turned:?}");
    println!("mirrored in a 224 px wide image: {:?}", r.flipped_horizontally(224));
    println!("at half scale: {:?}", r.scaled(0.5));
}
