//! A fixed-time traffic light controller for one crosswalk: cars green, amber, all red,
//! pedestrians walk, flashing (clearance: no one starts, those on it finish), all red, and
//! round again. A hold (manual override) lets the cycle run on until it reaches the held phase
//! and keeps it there, so that an override never skips a clearance.

/// What cars see.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CarSignal {
    Green,
    Amber,
    Red,
}

/// What pedestrians see.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WalkSignal {
    Walk,
    /// Clearance: finish crossing, do not start.
    Flashing,
    DontWalk,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    CarsGreen,
    CarsAmber,
    AllRedBeforeWalk,
    Walk,
    WalkClearance,
    AllRedBeforeCars,
}

impl Phase {
    const CYCLE: [Phase; 6] = [
        Phase::CarsGreen,
        Phase::CarsAmber,
        Phase::AllRedBeforeWalk,
        Phase::Walk,
        Phase::WalkClearance,
        Phase::AllRedBeforeCars,
    ];

    fn next(self) -> Phase {
        let i = Self::CYCLE.iter().position(|&p| p == self).unwrap_or(0);
        Self::CYCLE[(i + 1) % Self::CYCLE.len()]
    }

    pub fn cars(self) -> CarSignal {
        match self {
            Phase::CarsGreen => CarSignal::Green,
            Phase::CarsAmber => CarSignal::Amber,
            _ => CarSignal::Red,
        }
    }

    pub fn pedestrians(self) -> WalkSignal {
        match self {
            Phase::Walk => WalkSignal::Walk,
            Phase::WalkClearance => WalkSignal::Flashing,
            _ => WalkSignal::DontWalk,
        }
    }
}

/// Phase durations, seconds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Timing {
    pub cars_green: f32,
    pub amber: f32,
    pub all_red: f32,
    pub walk: f32,
    /// Long enough for someone who just started to cross at 1 m/s.
    pub clearance: f32,
}

impl Default for Timing {
    fn default() -> Self {
        Self {
            cars_green: 20.0,
            amber: 3.0,
            all_red: 1.5,
            walk: 10.0,
            clearance: 8.0,
        }
    }
}

impl Timing {
    pub fn duration(&self, phase: Phase) -> f32 {
        match phase {
            Phase::CarsGreen => self.cars_green,
            Phase::CarsAmber => self.amber,
            Phase::AllRedBeforeWalk | Phase::AllRedBeforeCars => self.all_red,
            Phase::Walk => self.walk,
            Phase::WalkClearance => self.clearance,
        }
    }

    pub fn cycle(&self) -> f32 {
        Phase::CYCLE.iter().map(|&p| self.duration(p)).sum()
    }
}

/// The manual override.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum LightMode {
    /// The fixed-time cycle.
    #[default]
    Auto,
    /// Hold green for cars (pedestrians wait).
    Cars,
    /// Hold walk for pedestrians (cars wait).
    Pedestrians,
}

impl LightMode {
    fn held(self) -> Option<Phase> {
        match self {
            LightMode::Auto => None,
            LightMode::Cars => Some(Phase::CarsGreen),
            LightMode::Pedestrians => Some(Phase::Walk),
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct TrafficLight {
    pub timing: Timing,
    pub mode: LightMode,
    phase: Phase,
    elapsed: f32,
}

impl TrafficLight {
    /// Start `offset` seconds into the cycle (so that several crossings are not in step).
    pub fn new(timing: Timing, offset: f32) -> Self {
        let mut light = Self {
            timing,
            mode: LightMode::Auto,
            phase: Phase::CarsGreen,
            elapsed: 0.0,
        };
        light.step(offset.rem_euclid(timing.cycle()));
        light
    }

    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// Seconds left in this phase (infinite while held).
    pub fn remaining(&self) -> f32 {
        if self.mode.held() == Some(self.phase) {
            f32::INFINITY
        } else {
            (self.timing.duration(self.phase) - self.elapsed).max(0.0)
        }
    }

    pub fn cars(&self) -> CarSignal {
        self.phase.cars()
    }

    pub fn pedestrians(&self) -> WalkSignal {
        self.phase.pedestrians()
    }

    pub fn step(&mut self, dt: f32) {
        self.elapsed += dt;
        while self.mode.held() != Some(self.phase)
            && self.elapsed >= self.timing.duration(self.phase)
        {
            self.elapsed -= self.timing.duration(self.phase);
            self.phase = self.phase.next();
        }
        if self.mode.held() == Some(self.phase) {
            self.elapsed = self.elapsed.min(self.timing.duration(self.phase));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cycle_runs_through_every_phase_with_clearances() {
        let t = Timing::default();
        let mut light = TrafficLight::new(t, 0.0);
        let mut seen = vec![light.phase()];
        for _ in 0..(t.cycle() * 100.0) as usize {
            light.step(0.01);
            if *seen.last().unwrap() != light.phase() {
                seen.push(light.phase());
            }
        }
        assert_eq!(&seen[..6], &Phase::CYCLE[..]);
        // Never green for both.
        for p in Phase::CYCLE {
            assert!(!(p.cars() == CarSignal::Green && p.pedestrians() == WalkSignal::Walk));
        }
    }

    #[test]
    fn phase_lengths_follow_the_timing() {
        let t = Timing::default();
        let mut light = TrafficLight::new(t, 0.0);
        let mut green = 0.0;
        while light.cars() == CarSignal::Green {
            light.step(0.05);
            green += 0.05;
        }
        assert!((green - t.cars_green).abs() < 0.06, "{green}");
        let offset = TrafficLight::new(t, t.cars_green + t.amber + t.all_red + 1.0);
        assert_eq!(offset.phase(), Phase::Walk);
    }

    #[test]
    fn a_hold_waits_for_its_phase_through_the_clearances_and_stays() {
        let t = Timing::default();
        let mut light = TrafficLight::new(t, 2.0); // cars green
        light.mode = LightMode::Pedestrians;
        // It does not jump: amber and all red come first.
        light.step(t.cars_green - 2.0 + 0.1);
        assert_eq!(light.phase(), Phase::CarsAmber);
        light.step(t.amber + t.all_red);
        assert_eq!(light.phase(), Phase::Walk);
        light.step(1000.0);
        assert_eq!(light.phase(), Phase::Walk);
        assert!(light.remaining().is_infinite());
        // Released, it goes on at once: the held phase has had its time.
        light.mode = LightMode::Auto;
        light.step(0.1);
        assert_eq!(light.phase(), Phase::WalkClearance);
    }
}
