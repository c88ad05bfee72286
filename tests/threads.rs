//! A detector's threads can be bounded (a robot keeps cores for its other
//! nodes): the work then runs on that many threads, with the same result.
mod common;
use obsdet::{Backend, Detector, Level};

#[test]
fn a_bounded_detector_runs_on_its_threads_with_the_same_mask() {
    let Some(frame) = common::real_frames().into_iter().next() else { return };
    for backend in [Backend::Cpu, Backend::CpuFull] {
        let mut all = Detector::new(backend, frame.params).unwrap();
        let want = all.detect_with(&frame.cloud, Level::Auto).unwrap();
        let mut one = Detector::new(backend, frame.params).unwrap();
        one.set_threads(1).unwrap();
        assert_eq!(one.threads(), 1);
        assert_eq!(one.install(rayon::current_num_threads), 1);
        let name = one.install(|| std::thread::current().name().map(str::to_owned));
        assert_eq!(name.as_deref(), Some("obsdet-0"), "the work runs on the detector's own thread");
        let got = one.detect_with(&frame.cloud, Level::Auto).unwrap();
        assert!(got.mask == want.mask, "{backend}: one thread gives another mask");
        one.set_threads(0).unwrap();
        assert_eq!(one.threads(), rayon::current_num_threads());
    }
}
