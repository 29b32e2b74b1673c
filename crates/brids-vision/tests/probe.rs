use brids_vision::*;
#[test]
fn probe() {
    let spec = SequenceSpec::new(1280, 960, Conditions::NOISY).unwrap();
    let mut seq = Sequence::new(spec, 3).unwrap();
    for _ in 0..3 {
        let t = std::time::Instant::now();
        let (img, _) = seq.next_frame().unwrap();
        eprintln!("render {:?}", t.elapsed());
        img.save("/tmp/probe.png").unwrap();
    }
}
