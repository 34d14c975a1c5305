// sRGB encoding for targets that don't encode in hardware (egui prefers non-sRGB targets).

// Linear [0, 1] → sRGB-encoded. Every stage pixel passes here, so the curve is Taylor's fit from
// three square roots (within 0.25/255 of the exact 1.055 c^(1/2.4) − 0.055 above the linear toe):
// software rasterisers pay for `pow` per pixel and channel.
fn srgb_encode(c: vec3<f32>) -> vec3<f32> {
    let s1 = sqrt(c);
    let s2 = sqrt(s1);
    let s3 = sqrt(s2);
    let curve = 0.662002687 * s1 + 0.684122060 * s2 - 0.323583601 * s3 - 0.0225411470 * c;
    return select(curve, c * 12.92, c <= vec3<f32>(0.0031308));
}
