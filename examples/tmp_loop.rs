#![allow(missing_docs)]
use mrvis::formfactor::recursive::{BoundForm, EvalParams, evaluate};
use mrvis::stored::StoredHierarchy;
use mrvis::{DVec2, Segment};
fn main() {
    let path = std::env::args().nth(1).unwrap();
    let n: usize = std::env::args().nth(2).unwrap().parse().unwrap();
    let eps: f64 = std::env::args().nth(3).unwrap().parse().unwrap();
    let h = StoredHierarchy::<mrvis_storage::codec::AnyFunction>::load(std::path::Path::new(&path))
        .unwrap();
    let s1 = Segment::new(DVec2::new(-1.0, 0.0), DVec2::new(1.0, 0.0));
    let s2 = Segment::new(DVec2::new(-1.0, 3.0), DVec2::new(1.0, 3.0));
    let p = EvalParams::new(eps, BoundForm::Tight);
    let r = evaluate(&h, s1, s2, &p).unwrap();
    let t = std::time::Instant::now();
    for _ in 0..n {
        std::hint::black_box(evaluate(&h, s1, s2, &p).unwrap());
    }
    println!("{:?} per query; bound {}", t.elapsed() / n as u32, r.bound);
}
