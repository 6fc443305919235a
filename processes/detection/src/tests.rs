use super::*;
use pico_ipc_types::{Beam, Header, SCAN_BEAMS};
use proptest::prelude::*;

fn scan_of(points: &[(f32, f32, f32, u32)]) -> ConditionedScan {
    let mut s = ConditionedScan::new(Header::at(1, 0));
    for &(x, y, r, i) in points {
        s.push(Beam {
            x_m: x,
            y_m: y,
            range_m: r,
            index: i,
        });
    }
    s
}

/// Beams of a square room 4 × 4 m seen from its centre (exact ranges).
fn room() -> ConditionedScan {
    let pts: Vec<_> = (0..SCAN_BEAMS)
        .map(|i| {
            let a = -2.0 + i as f32 * 4.0 / 999.0;
            let (s, c) = a.sin_cos();
            let r = (2.0 / c.abs().max(1e-6)).min(2.0 / s.abs().max(1e-6));
            (r * c, r * s, r, i as u32)
        })
        .collect();
    scan_of(&pts)
}

#[test]
fn a_square_room_gives_its_walls_and_concave_corners() {
    // The LRF sees ±2 rad: the front and side walls, and the two front corners.
    let mut d = Detector::new(DetectionConfig::default());
    let mut f = Features::new(Header::default());
    d.detect(&room(), &mut f);
    assert_eq!(f.segments().len(), 3, "{:?}", f.segments());
    assert_eq!(f.corners().len(), 2);
    for c in f.corners() {
        assert_eq!(c.kind(), Ok(CornerKind::Concave));
        assert!(
            (c.x_m.abs() - 2.0).abs() < 0.01 && (c.y_m.abs() - 2.0).abs() < 0.01,
            "{c:?}"
        );
    }
    assert!(f.gaps().is_empty());
}

#[test]
fn the_same_scan_gives_the_same_features() {
    let mut d = Detector::new(DetectionConfig::default());
    let (mut a, mut b) = (
        Features::new(Header::default()),
        Features::new(Header::default()),
    );
    d.detect(&room(), &mut a);
    d.detect(&room(), &mut b);
    assert_eq!(a.segments(), b.segments());
}

proptest! {
    /// Detection never panics and its output stays within the capacities,
    /// with finite numbers only, whatever the scan holds (NaN, ±inf,
    /// negative, all zero, all far, arbitrary counts).
    #[test]
    fn arbitrary_scans_give_bounded_finite_features(
        beams in proptest::collection::vec((proptest::num::f32::ANY, proptest::num::f32::ANY, proptest::num::f32::ANY, 0u32..1200), 0..SCAN_BEAMS),
        count in 0u32..3000,
        tick in 0u64..u64::MAX,
    ) {
        let mut s = scan_of(&beams);
        s.count = count;
        s.header.tick = tick;
        let mut d = Detector::new(DetectionConfig::default());
        let mut f = Features::new(Header::default());
        d.detect(&s, &mut f);
        prop_assert!(f.segments().len() <= MAX_SEGMENTS && f.corners().len() <= MAX_CORNERS && f.gaps().len() <= MAX_GAPS);
        prop_assert!(pico_ipc_types::Validate::validate(&f).is_ok());
    }

    /// Degenerate scans: all zero, all at one range, all the same point.
    #[test]
    fn degenerate_scans_do_not_panic(r in 0.0f32..20.0) {
        let mut d = Detector::new(DetectionConfig::default());
        let mut f = Features::new(Header::default());
        let same: Vec<_> = (0..SCAN_BEAMS as u32).map(|i| (r, 0.0, r, i)).collect();
        d.detect(&scan_of(&same), &mut f);
        let zero: Vec<_> = (0..SCAN_BEAMS as u32).map(|i| (0.0, 0.0, 0.0, i)).collect();
        d.detect(&scan_of(&zero), &mut f);
        prop_assert!(f.segments().len() <= MAX_SEGMENTS);
    }
}
