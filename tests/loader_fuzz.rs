#[test]
fn timing() {
    let t = std::time::Instant::now();
    let text = include_str!("../models/two_link.toml");
    for _ in 0..5 {
        fjgen::generate::Pipeline::from_str("m.toml", text).unwrap();
    }
    eprintln!("two_link x5: {:?}", t.elapsed());
    let t = std::time::Instant::now();
    let text = include_str!("../models/one_link.toml");
    for _ in 0..5 {
        fjgen::generate::Pipeline::from_str("m.toml", text).unwrap();
    }
    eprintln!("one_link x5: {:?}", t.elapsed());
}
