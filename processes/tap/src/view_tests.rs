use super::*;
use ratatui::Terminal;
use ratatui::backend::TestBackend;
use zerocopy::IntoBytes;

fn text(t: &Terminal<TestBackend>) -> String {
    let b = t.backend().buffer();
    let mut s = String::new();
    for y in 0..b.area.height {
        for x in 0..b.area.width {
            s.push_str(b[(x, y)].symbol());
        }
        s.push('\n');
    }
    s
}

#[test]
fn draws_the_pose_the_mission_and_the_laser() {
    let mut state = ViewState::default();
    let mut pose = Pose::new(1.0, 2.0, 0.0, LocaliserStatus::Tracking);
    pose.header = Header::at(42, 1_400_000_000);
    pose.localiser_id = pico_ipc_types::LocaliserVariant::Corners.id();
    state.take(topics::POSE.name, pose.as_bytes());
    let m = MissionState::transition("Plan", "Drive", "route 4-6-7");
    state.take(topics::MISSION_STATE.name, m.as_bytes());
    let mut truth = SimTruth {
        x_m: 1.0,
        y_m: 2.05,
        ..Default::default()
    };
    truth.header = Header::at(42, 1_400_000_000);
    state.take(topics::TRUTH.name, truth.as_bytes());
    let mut camera = Camera::fit(None, 40, 20);
    let mut t = Terminal::new(TestBackend::new(100, 24)).unwrap_or_else(|e| panic!("{e}"));
    t.draw(|f| draw(f, &state, None, &mut camera, "run-1", false))
        .unwrap_or_else(|e| panic!("{e}"));
    let screen = text(&t);
    for want in [
        "instance run-1",
        "tick 42   t 1.4 s",
        "mission: Drive",
        "Plan → Drive: route 4-6-7",
        "(1.00, 2.00) 0.00 rad Tracking",
        "corners generation 0",
        "error 0.050 m",
    ] {
        assert!(screen.contains(want), "{want:?} not on\n{screen}");
    }
    // PICO is drawn (braille dots) in the picture, which follows it.
    assert!(
        screen
            .chars()
            .any(|c| ('\u{2801}'..='\u{28ff}').contains(&c)),
        "{screen}"
    );
    assert_eq!(camera.centre, (1.0, 2.0));
}

#[test]
fn keys_zoom_pan_pause_and_quit() {
    let mut camera = Camera::fit(None, 40, 20);
    let mut paused = false;
    let none = KeyModifiers::NONE;
    assert!(key(KeyCode::Char('+'), none, &mut camera, &mut paused));
    assert!((camera.m_per_col - 0.08).abs() < 1e-12);
    assert!(key(KeyCode::Left, none, &mut camera, &mut paused));
    assert!(!camera.follow && camera.centre.0 < 0.0);
    assert!(key(KeyCode::Char(' '), none, &mut camera, &mut paused) && paused);
    assert!(!key(KeyCode::Char('q'), none, &mut camera, &mut paused));
    assert!(!key(
        KeyCode::Char('c'),
        KeyModifiers::CONTROL,
        &mut camera,
        &mut paused
    ));
}
