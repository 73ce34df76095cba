//! One episode recorded step by step: what `ncap trace` writes as CSV and
//! `ncap render` draws. Recorded through the one episode loop.

use ncap_core::ModuleActivity;

use crate::episode::{run_episode, EpisodeError, StepView};
use crate::policy::AnyPolicy;
use crate::swimmer::{Scenario, Start, SwimTask, Task};

/// One control step.
#[derive(Debug, Clone, PartialEq)]
pub struct StepRecord {
    /// Control step index.
    pub step: usize,
    /// Simulation time after the step, s.
    pub time: f64,
    /// Reward at the post-step state.
    pub reward: f64,
    /// Forward speed of the head, m/s.
    pub forward_speed: f64,
    /// Joint angles the policy saw, rad.
    pub joint_angles: Vec<f64>,
    /// Actions it chose.
    pub actions: Vec<f64>,
    /// NCAP only: oscillator outputs.
    pub oscillator: Option<(f32, f32)>,
    /// NCAP only: every module's units.
    pub units: Vec<ModuleActivity>,
    /// Each body's capsule axis in world coordinates after the step:
    /// `[x0, y0, x1, y1]` from tail end to head end, head body first.
    pub segments: Vec<[f64; 4]>,
    /// Navigate only: `to_target` after the step (head frame, m).
    pub to_target: Option<[f64; 2]>,
    /// NCAP only: the turn and speed commands the step ran with.
    pub commands: Option<ncap_core::Commands>,
}

/// A recorded episode.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    /// The task and body recorded.
    pub scenario: Scenario,
    /// Navigate only: the target's world (x, y) (fixed for the episode).
    pub target: Option<[f64; 2]>,
    /// The steps.
    pub steps: Vec<StepRecord>,
    /// The episode's return.
    pub episode_return: f64,
}

fn base_record(v: &StepView<'_>) -> StepRecord {
    StepRecord {
        step: v.step,
        time: v.time,
        reward: v.reward,
        forward_speed: v.task.forward_speed(),
        joint_angles: v.observation[..v.task.joints()].to_vec(),
        actions: v.actions.to_vec(),
        oscillator: None,
        units: Vec::new(),
        segments: crate::frame::body_segments(v.task),
        to_target: (v.task.task() == Task::Navigate).then(|| v.task.to_target()),
        commands: None,
    }
}

/// Run and record one episode of `steps` control steps in `scenario`.
pub fn record(
    policy: &AnyPolicy,
    scenario: Scenario,
    start: Start,
    steps: usize,
) -> Result<Recording, EpisodeError> {
    crate::limits::check(steps, crate::limits::MAX_RECORD_STEPS)
        .map_err(|m| EpisodeError::Limit(format!("recorded steps {m}")))?;
    let mut policy = policy.adapt(scenario.body())?;
    let mut task = SwimTask::new(scenario)?;
    let mut out = Vec::with_capacity(steps);
    let episode = match &mut policy {
        AnyPolicy::Ncap(p) => run_episode(&mut task, p, start, steps, |v, p| {
            let mut r = base_record(v);
            let act = p.controller().activity();
            r.oscillator = Some(act.oscillator());
            r.units = act.modules_iter().copied().collect();
            r.commands = Some(p.controller().commands());
            out.push(r);
        })?,
        // Other families have no circuit state to show.
        other => run_episode(&mut task, other.as_policy(), start, steps, |v, _| {
            out.push(base_record(v))
        })?,
    };
    let target = (scenario.task() == Task::Navigate).then(|| {
        let t = task.target();
        [t[0], t[1]]
    });
    Ok(Recording {
        scenario,
        target,
        steps: out,
        episode_return: episode.episode_return,
    })
}
