//! Developer tool: `cargo run --release --example diffimg -- TEST.exr REF.exr OUT.png`
//! writes a signed relative-difference image (red: test brighter, blue:
//! darker) and prints the bias per 8×8 block, to tell bias from noise.
fn main() {
    let a: Vec<String> = std::env::args().collect();
    if a.len() < 4 {
        eprintln!("usage: diffimg TEST.exr REF.exr OUT.png");
        std::process::exit(2);
    }
    let t = bounce::frame::Frame::read_exr(std::path::Path::new(&a[1])).expect("test image");
    let r = bounce::frame::Frame::read_exr(std::path::Path::new(&a[2])).expect("reference image");
    let lum = |p: glam::Vec3| (p.x + p.y + p.z) / 3.0;
    let mut img = image::RgbImage::new(t.width, t.height);
    for (i, (p, q)) in t.pixels.iter().zip(&r.pixels).enumerate() {
        let d = ((lum(*p) - lum(*q)) / (lum(*q) + 0.02)).clamp(-1.0, 1.0);
        let c = if d > 0.0 {
            [(255.0 * d) as u8, 0, 0]
        } else {
            [0, 0, (255.0 * -d) as u8]
        };
        img.put_pixel(i as u32 % t.width, i as u32 / t.width, image::Rgb(c));
    }
    let s = 4;
    image::imageops::resize(
        &img,
        t.width * s,
        t.height * s,
        image::imageops::FilterType::Nearest,
    )
    .save(&a[3])
    .expect("write png");
    let (mut lo, mut hi, mut n) = (0, 0, 0);
    for by in 0..t.height / 8 {
        for bx in 0..t.width / 8 {
            let (mut st, mut sr) = (0.0, 0.0);
            for y in 0..8 {
                for x in 0..8 {
                    st += lum(t.get(bx * 8 + x, by * 8 + y));
                    sr += lum(r.get(bx * 8 + x, by * 8 + y));
                }
            }
            if sr > 0.0 {
                n += 1;
                let q = st / sr;
                if q < 0.95 {
                    lo += 1;
                }
                if q > 1.05 {
                    hi += 1;
                }
            }
        }
    }
    println!(
        "mean ratio {:.4}; 8x8 blocks: {lo}/{n} more than 5% dark, {hi}/{n} more than 5% bright",
        t.mean() / r.mean()
    );
}
