//! The simulation on its own: no window, no renderer, each step one run of `FixedUpdate` at a
//! fixed `dt`. Used by `streetlife simulate`, the simulation tests and the benchmarks; the
//! systems are the ones the live window and the recorder run.

use std::time::Duration;

use bevy::prelude::*;
use serde::{Deserialize, Serialize};

use super::components::{
    AgentId, Born, Car, Motion, Pedestrian, SimClock, SimSettings, TrafficLights,
};
use super::ground::Ground;
use super::plugin::SimulationPlugin;

pub struct SimRunner {
    pub app: App,
    dt: Duration,
}

impl SimRunner {
    /// Set up and run `Startup` (lights, first agents).
    pub fn new(ground: Ground, settings: SimSettings, seed: u64, rate_hz: f64) -> Self {
        let mut app = App::new();
        app.insert_resource(ground)
            .insert_resource(settings)
            .init_resource::<Time>()
            .add_plugins(SimulationPlugin { seed });
        app.finish();
        app.cleanup();
        app.world_mut().run_schedule(Startup);
        Self {
            app,
            dt: Duration::from_secs_f64(1.0 / rate_hz),
        }
    }

    pub fn dt(&self) -> f32 {
        self.dt.as_secs_f32()
    }

    pub fn step(&mut self) {
        self.app
            .world_mut()
            .resource_mut::<Time>()
            .advance_by(self.dt);
        self.app.world_mut().run_schedule(FixedUpdate);
    }

    pub fn world(&self) -> &World {
        self.app.world()
    }

    pub fn world_mut(&mut self) -> &mut World {
        self.app.world_mut()
    }

    /// Simulated seconds so far.
    pub fn time(&self) -> f32 {
        self.world().resource::<SimClock>().time
    }

    /// Every agent now, in id order.
    pub fn agents(&mut self) -> Vec<AgentState> {
        let mut q = self.app.world_mut().query::<(
            &AgentId,
            &Motion,
            Has<Pedestrian>,
            Option<&Car>,
            Option<&Born>,
        )>();
        let mut out: Vec<AgentState> = q
            .iter(self.app.world())
            .map(|(id, m, is_ped, car, born)| AgentState {
                id: id.0,
                kind: if is_ped {
                    AgentKind::Pedestrian
                } else {
                    AgentKind::Car
                },
                position: m.position,
                velocity: m.velocity,
                heading: m.heading,
                lane: car.map(|c| c.lane),
                s: car.map(|c| c.s),
                born: born.map(|b| b.0),
            })
            .collect();
        out.sort_by_key(|a| a.id);
        out
    }

    pub fn settings_mut(&mut self) -> Mut<'_, SimSettings> {
        self.app.world_mut().resource_mut::<SimSettings>()
    }

    pub fn lights(&self) -> &TrafficLights {
        self.world().resource::<TrafficLights>()
    }

    pub fn ground(&self) -> &Ground {
        self.world().resource::<Ground>()
    }

    /// Run for `seconds`, recording every agent's trajectory at every step.
    pub fn trace(&mut self, seconds: f32, mut progress: impl FnMut(u64)) -> Trace {
        let steps = (seconds / self.dt()).round() as u64;
        let mut trace = Trace {
            dt: self.dt(),
            seconds: steps as f32 * self.dt(),
            agents: Vec::new(),
            lights: Vec::new(),
        };
        let mut index: std::collections::HashMap<u64, usize> = Default::default();
        let mut record = |runner: &mut SimRunner, trace: &mut Trace| {
            let t = runner.time();
            for a in runner.agents() {
                let k = *index.entry(a.id).or_insert_with(|| {
                    trace.agents.push(TraceAgent {
                        id: a.id,
                        kind: a.kind,
                        born: a.born.unwrap_or(t),
                        samples: Vec::new(),
                    });
                    trace.agents.len() - 1
                });
                trace.agents[k]
                    .samples
                    .push([t, a.position.x, a.position.y, a.heading]);
            }
            for (i, light) in runner.lights().0.iter().enumerate() {
                let phase = format!("{:?}", light.phase());
                if trace.lights.len() <= i {
                    trace.lights.push(Vec::new());
                }
                if trace.lights[i].last().is_none_or(|(_, p)| *p != phase) {
                    trace.lights[i].push((t, phase));
                }
            }
        };
        record(self, &mut trace);
        for step in 0..steps {
            self.step();
            record(self, &mut trace);
            progress(step + 1);
        }
        trace
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum AgentKind {
    Pedestrian,
    Car,
}

/// One agent at one moment.
#[derive(Clone, Debug, PartialEq)]
pub struct AgentState {
    pub id: u64,
    pub kind: AgentKind,
    pub position: Vec2,
    pub velocity: Vec2,
    pub heading: f32,
    pub lane: Option<usize>,
    pub s: Option<f32>,
    /// When it entered the scene, simulated seconds (agents placed by hand have none).
    pub born: Option<f32>,
}

/// Every agent's trajectory over a run (`streetlife simulate --trace`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Trace {
    /// Step, seconds.
    pub dt: f32,
    pub seconds: f32,
    pub agents: Vec<TraceAgent>,
    /// Per light, each phase change: (time, phase).
    pub lights: Vec<Vec<(f32, String)>>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TraceAgent {
    pub id: u64,
    pub kind: AgentKind,
    pub born: f32,
    /// (t, x, z, heading) in the ground frame: metres, seconds, radians (0 faces +z).
    pub samples: Vec<[f32; 4]>,
}
