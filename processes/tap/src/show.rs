//! How the tap shows each sample: a JSON summary, big arrays shortened.

use pico_ipc_types::*;
use serde_json::{Value, json};

/// A sample the tap can show: a one-line JSON summary (big arrays shortened).
pub trait Show {
    /// The summary.
    fn show(&self) -> Value;
}

fn header(h: &Header) -> Value {
    json!({"tick": h.tick, "t_s": h.stamp_s(), "seq": h.seq, "pid": h.pid})
}

impl Show for RawScan {
    fn show(&self) -> Value {
        let r = self.ranges();
        let valid: Vec<f32> = r.iter().copied().filter(|v| *v > 0.1).collect();
        json!({"header": header(&self.header), "beams": r.len(), "angle_min_rad": self.angle_min_rad, "angle_increment_rad": self.angle_increment_rad, "returns_over_0.1_m": valid.len(),
               "min_m": valid.iter().copied().fold(f32::INFINITY, f32::min), "max_m": valid.iter().copied().fold(0.0, f32::max)})
    }
}
impl Show for Odometry {
    fn show(&self) -> Value {
        json!({"header": header(&self.header), "x_m": self.x_m, "y_m": self.y_m, "yaw_rad": self.yaw_rad})
    }
}
impl Show for ConditionedScan {
    fn show(&self) -> Value {
        json!({"header": header(&self.header), "points": self.beams().len(), "filtered": self.filtered})
    }
}
impl Show for ConditionedOdometry {
    fn show(&self) -> Value {
        json!({"header": header(&self.header), "x_m": self.x_m, "y_m": self.y_m, "yaw_rad": self.yaw_rad,
               "dx_m": self.dx_m, "dy_m": self.dy_m, "dyaw_rad": self.dyaw_rad})
    }
}
impl Show for Tracks {
    fn show(&self) -> Value {
        let tracks: Vec<Value> = self
            .tracks()
            .iter()
            .map(|t| {
                json!({"id": t.id, "x_m": t.x_m, "y_m": t.y_m, "v_mps": [t.vx_mps, t.vy_mps],
                            "radius_m": t.radius_m, "age": t.age, "moving": t.moving == 1})
            })
            .collect();
        json!({"header": header(&self.header), "tracks": tracks})
    }
}
impl Show for Features {
    fn show(&self) -> Value {
        let seg: Vec<Value> = self
            .segments()
            .iter()
            .map(|s| json!([s.x0_m, s.y0_m, s.x1_m, s.y1_m]))
            .collect();
        let cor: Vec<Value> = self
            .corners()
            .iter()
            .map(|c| json!([c.x_m, c.y_m, c.kind().map(|k| k.name()).unwrap_or("?")]))
            .collect();
        let gap: Vec<Value> = self
            .gaps()
            .iter()
            .map(|g| json!([g.x0_m, g.y0_m, g.x1_m, g.y1_m]))
            .collect();
        json!({"header": header(&self.header), "segments_robot_frame": seg, "corners": cor, "gaps": gap, "dead_spots": self.dead_spots})
    }
}
impl Show for Pose {
    fn show(&self) -> Value {
        json!({"header": header(&self.header), "x_m": self.x_m, "y_m": self.y_m, "yaw_rad": self.yaw_rad,
               "status": self.status().map(|s| s.name()).unwrap_or("?"), "localiser": self.localiser_id, "generation": self.generation})
    }
}
impl Show for InitialPose {
    fn show(&self) -> Value {
        json!({"header": header(&self.header), "x_m": self.x_m, "y_m": self.y_m, "yaw_rad": self.yaw_rad, "yaw_known": self.yaw_known == 1})
    }
}
impl Show for Route {
    fn show(&self) -> Value {
        let ids: Vec<u32> = self.points().iter().map(|p| p.id).collect();
        json!({"header": header(&self.header), "status": self.status().map(|s| s.name()).unwrap_or("?"), "goal": self.goal, "points": ids, "length_m": self.length_m})
    }
}
impl Show for MissionGoal {
    fn show(&self) -> Value {
        json!({"header": header(&self.header), "active": self.active == 1, "goal": self.goal, "blocked": self.blocked()})
    }
}
impl Show for DriveTarget {
    fn show(&self) -> Value {
        json!({"header": header(&self.header), "mode": self.mode().map(|m| m.name()).unwrap_or("?"), "x_m": self.x_m, "y_m": self.y_m,
               "yaw_rad": self.yaw_rad, "v": [self.vx_mps, self.vy_mps, self.wz_radps], "avoid": self.avoid == 1,
               "path": self.path(), "face_at_end": self.face_at_end == 1})
    }
}
impl Show for BaseCommand {
    fn show(&self) -> Value {
        json!({"header": header(&self.header), "vx_mps": self.vx_mps, "vy_mps": self.vy_mps, "wz_radps": self.wz_radps})
    }
}
impl Show for MissionState {
    fn show(&self) -> Value {
        json!({"header": header(&self.header), "event": self.event().map(|e| e.name()).unwrap_or("?"),
               "from": self.from.as_str(), "to": self.to.as_str(), "text": self.text.as_str(), "cabinet": self.cabinet})
    }
}
impl Show for Heartbeat {
    fn show(&self) -> Value {
        json!({"header": header(&self.header), "worker": self.name.as_str(), "health": self.health().map(|h| h.name()).unwrap_or("?"),
               "steps": self.steps, "published": self.published, "rejected": self.rejected})
    }
}
impl Show for SupervisorAlert {
    fn show(&self) -> Value {
        json!({"header": header(&self.header), "kind": self.kind().map(|k| k.name()).unwrap_or("?"), "standstill_s": self.standstill_s, "text": self.text.as_str()})
    }
}
impl Show for SimTruth {
    fn show(&self) -> Value {
        json!({"header": header(&self.header), "x_m": self.x_m, "y_m": self.y_m, "yaw_rad": self.yaw_rad, "people": self.people()})
    }
}
impl Show for RefereeEvent {
    fn show(&self) -> Value {
        json!({"header": header(&self.header), "kind": self.kind().map(|k| k.name()).unwrap_or("?"), "value": self.value, "text": self.text.as_str()})
    }
}
