//! `pico tap view`: a live terminal view of a running set — the map, the
//! laser points, the detected walls and corners, PICO's estimated pose and
//! (in simulation) its true one, the people, the drive target, the route and
//! the mission's state — drawn with ratatui on any terminal, SSH included.
//!
//! Keys: `+`/`-` zoom, arrows pan, `f` follows PICO again, `space` pauses
//! the picture (the tap keeps draining), `q`, `Esc` or `Ctrl-C` quit.

use super::seen::{Seen, mission_line, seen};
use super::{TapError, Tapped, tap_node};
use pico_harness::Flow;
use pico_ipc_types::*;
use pico_world::Map;
use ratatui::Frame;
use ratatui::crossterm::event::{self, Event, KeyCode, KeyEventKind, KeyModifiers};
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Style};
use ratatui::symbols::Marker;
use ratatui::text::{Line as TextLine, Span};
use ratatui::widgets::canvas::{Canvas, Circle, Context, Line, Points};
use ratatui::widgets::{Block, Paragraph, Wrap};
use std::collections::VecDeque;
use std::time::{Duration, Instant};

/// The newest of everything the view shows.
#[derive(Default)]
pub struct ViewState {
    /// The base's ground truth.
    pub truth: Option<SimTruth>,
    /// The localiser's pose (the newest generation's).
    pub pose: Option<Pose>,
    /// The conditioned scan.
    pub scan: Option<Box<ConditionedScan>>,
    /// Walls, corners and gaps.
    pub features: Option<Box<Features>>,
    /// What the tracker follows.
    pub tracks: Option<Box<Tracks>>,
    /// The planner's route.
    pub route: Option<Route>,
    /// The mission's drive target.
    pub target: Option<DriveTarget>,
    /// The mission's state now.
    pub state: String,
    /// The last state changes and announcements, newest last.
    pub log: VecDeque<String>,
    /// The newest tick heard.
    pub tick: u64,
    /// Its robot time.
    pub t_s: f64,
}

const LOG_LINES: usize = 6;

impl ViewState {
    /// Takes in one sample of `service`.
    pub fn take(&mut self, service: &str, bytes: &[u8]) {
        let header = super::header_of(bytes);
        if let Some(h) = header.filter(|h| h.tick >= self.tick && service != topics::HEARTBEAT.name)
        {
            self.tick = h.tick;
            self.t_s = h.stamp_s();
        }
        match seen(service, bytes) {
            Some(Seen::Truth(t)) => self.truth = Some(t),
            Some(Seen::Pose(p)) if self.pose.is_none_or(|old| p.generation >= old.generation) => {
                self.pose = Some(p);
            }
            Some(Seen::Conditioned(c)) => self.scan = Some(c),
            Some(Seen::Features(f)) => self.features = Some(f),
            Some(Seen::Tracks(t)) => self.tracks = Some(t),
            Some(Seen::Route(r)) => self.route = Some(*r),
            Some(Seen::Target(t)) => self.target = Some(t),
            Some(Seen::Mission(m)) => {
                if m.event() == Ok(MissionEvent::Transition) {
                    self.state = m.to.as_str().to_owned();
                }
                self.log.push_back(mission_line(&m));
                while self.log.len() > LOG_LINES {
                    self.log.pop_front();
                }
            }
            _ => {}
        }
    }

    /// Where PICO believes it is (else where it is).
    fn robot(&self) -> Option<(f64, f64, f64)> {
        self.pose
            .map(|p| (p.x_m, p.y_m, p.yaw_rad))
            .or(self.truth.map(|t| (t.x_m, t.y_m, t.yaw_rad)))
    }
}

/// What part of the map frame the picture shows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// The centre, map frame.
    pub centre: (f64, f64),
    /// Metres per terminal column (a row is two columns tall).
    pub m_per_col: f64,
    /// Whether the centre follows PICO.
    pub follow: bool,
}

impl Camera {
    /// A camera that shows `map` whole in an area of `cols` × `rows` cells.
    pub fn fit(map: Option<&Map>, cols: u16, rows: u16) -> Self {
        let pts: Vec<_> = map.map(|m| m.points.clone()).unwrap_or_default();
        if pts.is_empty() {
            return Self {
                centre: (0.0, 0.0),
                m_per_col: 0.1,
                follow: true,
            };
        }
        let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
        for p in &pts {
            (x0, y0, x1, y1) = (x0.min(p.x), y0.min(p.y), x1.max(p.x), y1.max(p.y));
        }
        let (cols, rows) = (f64::from(cols.max(1)), f64::from(rows.max(1)));
        Self {
            centre: ((x0 + x1) / 2.0, (y0 + y1) / 2.0),
            m_per_col: ((x1 - x0) / cols).max((y1 - y0) / (2.0 * rows)) * 1.05,
            follow: false,
        }
    }

    fn bounds(&self, area: Rect) -> ([f64; 2], [f64; 2]) {
        let half_w = f64::from(area.width) * self.m_per_col / 2.0;
        let half_h = f64::from(area.height) * 2.0 * self.m_per_col / 2.0;
        (
            [self.centre.0 - half_w, self.centre.0 + half_w],
            [self.centre.1 - half_h, self.centre.1 + half_h],
        )
    }
}

fn to_map((px, py, yaw): (f64, f64, f64), x: f64, y: f64) -> (f64, f64) {
    let (s, c) = yaw.sin_cos();
    (px + c * x - s * y, py + s * x + c * y)
}

fn robot_shape(ctx: &mut Context, (x, y, yaw): (f64, f64, f64), color: Color) {
    ctx.draw(&Circle {
        x,
        y,
        radius: 0.2,
        color,
    });
    ctx.draw(&Line {
        x1: x,
        y1: y,
        x2: x + 0.35 * yaw.cos(),
        y2: y + 0.35 * yaw.sin(),
        color,
    });
}

fn picture(frame: &mut Frame, area: Rect, state: &ViewState, map: Option<&Map>, camera: &Camera) {
    let inner = Block::bordered().inner(area);
    let (xb, yb) = camera.bounds(inner);
    let canvas = Canvas::default()
        .block(Block::bordered().title(" map frame "))
        .marker(Marker::Braille)
        .x_bounds(xb)
        .y_bounds(yb)
        .paint(|ctx| {
            if let Some(m) = map {
                for w in &m.walls {
                    ctx.draw(&Line {
                        x1: w.a.x,
                        y1: w.a.y,
                        x2: w.b.x,
                        y2: w.b.y,
                        color: Color::Gray,
                    });
                }
                for c in &m.cabinets {
                    let f = c.front();
                    ctx.draw(&Line {
                        x1: f.a.x,
                        y1: f.a.y,
                        x2: f.b.x,
                        y2: f.b.y,
                        color: Color::Yellow,
                    });
                }
            }
            ctx.layer();
            if let Some(route) = &state.route {
                for w in route.points().windows(2) {
                    ctx.draw(&Line {
                        x1: f64::from(w[0].x_m),
                        y1: f64::from(w[0].y_m),
                        x2: f64::from(w[1].x_m),
                        y2: f64::from(w[1].y_m),
                        color: Color::Blue,
                    });
                }
            }
            let Some(robot) = state.robot() else { return };
            if let Some(scan) = &state.scan {
                let pts: Vec<(f64, f64)> = scan
                    .beams()
                    .iter()
                    .map(|b| to_map(robot, f64::from(b.x_m), f64::from(b.y_m)))
                    .collect();
                ctx.draw(&Points {
                    coords: &pts,
                    color: Color::Cyan,
                });
            }
            ctx.layer();
            if let Some(f) = &state.features {
                for s in f.segments() {
                    let a = to_map(robot, f64::from(s.x0_m), f64::from(s.y0_m));
                    let b = to_map(robot, f64::from(s.x1_m), f64::from(s.y1_m));
                    ctx.draw(&Line {
                        x1: a.0,
                        y1: a.1,
                        x2: b.0,
                        y2: b.1,
                        color: Color::Green,
                    });
                }
                let corners: Vec<(f64, f64)> = f
                    .corners()
                    .iter()
                    .map(|c| to_map(robot, f64::from(c.x_m), f64::from(c.y_m)))
                    .collect();
                for c in corners {
                    ctx.draw(&Circle {
                        x: c.0,
                        y: c.1,
                        radius: 0.06,
                        color: Color::Magenta,
                    });
                }
            }
            // What the tracker follows: moving things yellow, with where
            // they will be in a second.
            for k in state.tracks.iter().flat_map(|t| t.moving()) {
                let (x, y) = (f64::from(k.x_m), f64::from(k.y_m));
                let at = to_map(robot, x, y);
                let ahead = to_map(robot, x + f64::from(k.vx_mps), y + f64::from(k.vy_mps));
                ctx.draw(&Circle {
                    x: at.0,
                    y: at.1,
                    radius: f64::from(k.radius_m).max(0.1),
                    color: Color::Yellow,
                });
                ctx.draw(&Line {
                    x1: at.0,
                    y1: at.1,
                    x2: ahead.0,
                    y2: ahead.1,
                    color: Color::Yellow,
                });
            }
            if let Some(t) = &state.target
                && matches!(t.mode(), Ok(DriveMode::GoTo | DriveMode::Follow))
            {
                ctx.print(
                    t.x_m,
                    t.y_m,
                    Span::styled("×", Style::new().fg(Color::LightGreen)),
                );
            }
            ctx.layer();
            if let Some(t) = &state.truth {
                for p in t.people() {
                    ctx.draw(&Circle {
                        x: f64::from(p[0]),
                        y: f64::from(p[1]),
                        radius: 0.25,
                        color: Color::LightRed,
                    });
                }
                robot_shape(ctx, (t.x_m, t.y_m, t.yaw_rad), Color::Red);
            }
            if let Some(p) = &state.pose {
                robot_shape(ctx, (p.x_m, p.y_m, p.yaw_rad), Color::LightYellow);
            }
        });
    frame.render_widget(canvas, area);
}

fn panel(
    state: &ViewState,
    instance: &str,
    paused: bool,
    camera: &Camera,
) -> Vec<TextLine<'static>> {
    let key = |k: &str, c: Color| Span::styled(k.to_owned(), Style::new().fg(c));
    let mut lines = vec![
        TextLine::from(format!(
            "instance {instance}{}",
            if paused { "  [paused]" } else { "" }
        )),
        TextLine::from(format!("tick {}   t {:.1} s", state.tick, state.t_s)),
        TextLine::from(format!(
            "mission: {}",
            if state.state.is_empty() {
                "?"
            } else {
                &state.state
            }
        )),
    ];
    lines.extend(state.log.iter().map(|l| TextLine::from(format!("  {l}"))));
    if let Some(p) = &state.pose {
        lines.push(TextLine::from(vec![
            key("pose ", Color::LightYellow),
            Span::raw(format!(
                "({:.2}, {:.2}) {:.2} rad {}",
                p.x_m,
                p.y_m,
                p.yaw_rad,
                p.status().map_or("?", |s| s.name())
            )),
        ]));
        lines.push(TextLine::from(format!(
            "     {} generation {}, σ {:.2} m",
            localiser_name(p.localiser_id),
            p.generation,
            p.xy_std_m
        )));
    }
    if let Some(t) = &state.truth {
        let err = state
            .pose
            .map(|p| format!(", error {:.3} m", (p.x_m - t.x_m).hypot(p.y_m - t.y_m)))
            .unwrap_or_default();
        lines.push(TextLine::from(vec![
            key("truth ", Color::Red),
            Span::raw(format!("({:.2}, {:.2}){err}", t.x_m, t.y_m)),
        ]));
    }
    if let Some(t) = &state.target {
        lines.push(TextLine::from(vec![
            key("target ", Color::LightGreen),
            Span::raw(format!(
                "{} ({:.2}, {:.2})",
                t.mode().map_or("?", |m| m.name()),
                t.x_m,
                t.y_m
            )),
        ]));
    }
    if let Some(r) = &state.route {
        let ids: Vec<String> = r.points().iter().map(|p| p.id.to_string()).collect();
        lines.push(TextLine::from(vec![
            key("route ", Color::Blue),
            Span::raw(format!("{} ({:.1} m)", ids.join("-"), r.length_m)),
        ]));
    }
    let (beams, walls, corners) = (
        state.scan.as_ref().map_or(0, |s| s.beams().len()),
        state.features.as_ref().map_or(0, |f| f.segments().len()),
        state.features.as_ref().map_or(0, |f| f.corners().len()),
    );
    lines.push(TextLine::from(vec![
        key("scan ", Color::Cyan),
        Span::raw(format!("{beams} points, ")),
        key("walls ", Color::Green),
        Span::raw(format!("{walls}, ")),
        key("corners ", Color::Magenta),
        Span::raw(format!("{corners}")),
    ]));
    lines.push(TextLine::from(format!(
        "zoom {:.2} m/column{}",
        camera.m_per_col,
        if camera.follow { ", following" } else { "" }
    )));
    lines.push(TextLine::from(""));
    lines.push(TextLine::from("+/- zoom  arrows pan  f follow"));
    lines.push(TextLine::from("space pause  q quit"));
    lines
}

/// Draws one frame.
pub fn draw(
    frame: &mut Frame,
    state: &ViewState,
    map: Option<&Map>,
    camera: &mut Camera,
    instance: &str,
    paused: bool,
) {
    let [left, right] =
        Layout::horizontal([Constraint::Min(20), Constraint::Length(44)]).areas(frame.area());
    if camera.follow
        && let Some((x, y, _)) = state.robot()
    {
        camera.centre = (x, y);
    }
    picture(frame, left, state, map, camera);
    let text = Paragraph::new(panel(state, instance, paused, camera))
        .block(Block::bordered().title(" pico tap view "))
        .wrap(Wrap { trim: false });
    frame.render_widget(text, right);
}

/// What a key does to the view; `false` to quit.
fn key(code: KeyCode, mods: KeyModifiers, camera: &mut Camera, paused: &mut bool) -> bool {
    let step = 8.0 * camera.m_per_col;
    match code {
        KeyCode::Char('q') | KeyCode::Esc => return false,
        KeyCode::Char('c') if mods.contains(KeyModifiers::CONTROL) => return false,
        KeyCode::Char('+') | KeyCode::Char('=') => camera.m_per_col /= 1.25,
        KeyCode::Char('-') => camera.m_per_col *= 1.25,
        KeyCode::Char('f') => camera.follow = true,
        KeyCode::Char(' ') => *paused = !*paused,
        KeyCode::Left => (camera.centre.0, camera.follow) = (camera.centre.0 - step, false),
        KeyCode::Right => (camera.centre.0, camera.follow) = (camera.centre.0 + step, false),
        KeyCode::Up => (camera.centre.1, camera.follow) = (camera.centre.1 + 2.0 * step, false),
        KeyCode::Down => (camera.centre.1, camera.follow) = (camera.centre.1 - 2.0 * step, false),
        _ => {}
    }
    camera.m_per_col = camera.m_per_col.clamp(0.005, 5.0);
    true
}

/// Restores the terminal however the view ends.
struct TerminalGuard;

impl Drop for TerminalGuard {
    fn drop(&mut self) {
        ratatui::restore();
    }
}

/// `pico tap view`: runs until `q`, Ctrl-C, SIGTERM or the set's end.
#[allow(clippy::disallowed_methods)] // redraws are paced in wall time
pub fn view(instance: Option<&str>, map: Option<&std::path::Path>) -> Result<(), TapError> {
    let instance = pico_supervisor::client::pick_instance(instance)?;
    let map_path = map
        .map(std::path::Path::to_path_buf)
        .or_else(|| pico_supervisor::about::About::read(&instance)?.map);
    let map = map_path
        .as_deref()
        .map(Map::load)
        .transpose()
        .map_err(|e| TapError::BadInput(e.to_string()))?;
    let watched = [
        topics::TRUTH.name,
        topics::POSE.name,
        topics::PERCEPTION_SCAN.name,
        topics::FEATURES.name,
        topics::TRACKS.name,
        topics::ROUTE.name,
        topics::DRIVE_TARGET.name,
        topics::MISSION_STATE.name,
    ];
    let mut node = tap_node(&instance, topics::roles::OTHER)?;
    let mut taps: Vec<Box<dyn Tapped>> = super::services()
        .iter()
        .filter(|s| watched.contains(&s.name()))
        .map(|s| s.subscribe(&mut node))
        .collect::<Result<_, _>>()?;
    let mut terminal = ratatui::try_init()
        .map_err(|e| TapError::BadInput(format!("pico tap view needs a terminal: {e}")))?;
    let _guard = TerminalGuard;
    let size = terminal.size()?;
    let mut camera = Camera::fit(
        map.as_ref(),
        size.width.saturating_sub(46),
        size.height.saturating_sub(2),
    );
    let mut state = ViewState::default();
    let mut paused = false;
    let mut newest: Vec<u8> = Vec::new();
    let mut drawn: Option<Instant> = None;
    let mut watch = super::SetWatch::new(&instance, Instant::now());
    let name = instance.name().to_owned();
    node.run(|wake| -> Result<Flow, TapError> {
        for t in taps.iter_mut() {
            let service = t.name();
            // Every mission message and pose counts (the log, the newest
            // generation); of the rest only the newest is drawn, so only it
            // is decoded.
            let every = service == topics::MISSION_STATE.name || service == topics::POSE.name;
            newest.clear();
            t.drain(&mut |s| {
                if paused {
                    return Ok(());
                }
                if every {
                    state.take(service, s.bytes());
                } else {
                    newest.clear();
                    newest.extend_from_slice(s.bytes());
                }
                Ok(())
            })?;
            if !newest.is_empty() {
                state.take(service, &newest);
            }
        }
        while event::poll(Duration::ZERO)? {
            if let Event::Key(k) = event::read()?
                && k.kind == KeyEventKind::Press
                && !key(k.code, k.modifiers, &mut camera, &mut paused)
            {
                return Ok(Flow::Stop);
            }
            drawn = None;
        }
        if watch.gone(wake.now) {
            return Ok(Flow::Stop);
        }
        if drawn.is_none_or(|d| wake.now.saturating_duration_since(d) >= Duration::from_millis(50))
        {
            terminal.draw(|f| draw(f, &state, map.as_ref(), &mut camera, &name, paused))?;
            drawn = Some(wake.now);
        }
        Ok(Flow::WaitAtMost(Duration::from_millis(50)))
    })?;
    Ok(())
}

#[cfg(test)]
#[path = "view_tests.rs"]
mod tests;
