#[test]
fn every_number_has_a_range() {
    let gaps = pico_harness::config::range_gaps::<super::DetectionConfig>();
    assert!(gaps.is_empty(), "{gaps:#?}");
}
