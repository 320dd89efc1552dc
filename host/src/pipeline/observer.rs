//! Progress of a run, reported to an observer instead of printed by the pipeline: the
//! terminal's progress bar is one observer, a test can attach another.

use crate::io::journal::JournalEntry;
use crate::report::RegionResult;

/// The stages of a run, in the order the data flows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// Job → components, model and plan.
    Resolve,
    /// Plan → journaled points.
    Acquire,
    /// Points → per-region and overall calibrations.
    Calibrate,
    /// Validation targets sent uncompensated and compensated, and measured.
    Validate,
    /// ISO 9283 test poses sent uncompensated and compensated, n cycles each, and measured.
    Iso9283,
    /// Outputs and report.
    Write,
}

impl Stage {
    /// The stage's name, for progress lines.
    pub fn as_str(self) -> &'static str {
        match self {
            Stage::Resolve => "resolving",
            Stage::Acquire => "acquiring",
            Stage::Calibrate => "calibrating",
            Stage::Validate => "validating",
            Stage::Iso9283 => "ISO 9283",
            Stage::Write => "writing",
        }
    }
}

/// Told what a run does as it does it. Every method has an empty default.
pub trait Observer {
    /// A stage starts; `points` is how many points it will acquire (0 when it moves nothing).
    fn stage_started(&mut self, _stage: Stage, _points: usize) {}
    /// A point is on disk: acquired now, or found in the journal of a resumed run (`resumed`).
    fn point_acquired(&mut self, _entry: &JournalEntry, _resumed: bool) {}
    /// A region's calibration and evaluation are done.
    fn region_calibrated(&mut self, _result: &RegionResult) {}
    /// A stage is done.
    fn stage_finished(&mut self, _stage: Stage) {}
}

/// An observer that ignores everything.
#[derive(Debug, Clone, Copy, Default)]
pub struct Silent;

impl Observer for Silent {}

/// Times each stage (wall clock) and passes every event on to another observer.
pub struct StageTimer<'a> {
    inner: &'a mut dyn Observer,
    running: Option<(Stage, std::time::Instant)>,
    times: Vec<(Stage, std::time::Duration)>,
}

impl<'a> StageTimer<'a> {
    /// Times the stages told to `inner`.
    pub fn new(inner: &'a mut dyn Observer) -> Self {
        StageTimer {
            inner,
            running: None,
            times: Vec::new(),
        }
    }

    /// Each finished stage and its wall time, in the order they ran.
    pub fn times(&self) -> &[(Stage, std::time::Duration)] {
        &self.times
    }
}

impl Observer for StageTimer<'_> {
    fn stage_started(&mut self, stage: Stage, points: usize) {
        self.running = Some((stage, std::time::Instant::now()));
        self.inner.stage_started(stage, points);
    }

    fn point_acquired(&mut self, entry: &JournalEntry, resumed: bool) {
        self.inner.point_acquired(entry, resumed);
    }

    fn region_calibrated(&mut self, result: &RegionResult) {
        self.inner.region_calibrated(result);
    }

    fn stage_finished(&mut self, stage: Stage) {
        self.inner.stage_finished(stage);
        if let Some((running, started)) = self.running.take()
            && running == stage
        {
            self.times.push((stage, started.elapsed()));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Counts what reaches it.
    #[derive(Default)]
    struct Counter {
        started: Vec<Stage>,
        finished: Vec<Stage>,
    }

    impl Observer for Counter {
        fn stage_started(&mut self, stage: Stage, _points: usize) {
            self.started.push(stage);
        }
        fn stage_finished(&mut self, stage: Stage) {
            self.finished.push(stage);
        }
    }

    #[test]
    fn the_timer_records_each_stage_once_in_order_and_passes_events_on() {
        let mut counter = Counter::default();
        let mut timer = StageTimer::new(&mut counter);
        for stage in [Stage::Resolve, Stage::Acquire, Stage::Write] {
            timer.stage_started(stage, 3);
            timer.stage_finished(stage);
        }
        // A finish without its start is passed on but not timed.
        timer.stage_finished(Stage::Validate);
        let stages: Vec<Stage> = timer.times().iter().map(|(s, _)| *s).collect();
        assert_eq!(stages, [Stage::Resolve, Stage::Acquire, Stage::Write]);
        assert_eq!(
            counter.started,
            [Stage::Resolve, Stage::Acquire, Stage::Write]
        );
        assert_eq!(
            counter.finished,
            [
                Stage::Resolve,
                Stage::Acquire,
                Stage::Write,
                Stage::Validate
            ]
        );
    }
}
