//! A scene validated whole: its named settings ([`crate::settings::check`]), what it says
//! ([`Scene::validate`]) and the step it can be run at ([`StepPlan::new`]). A module of its
//! own so that the step plan and the settings' check, which plans candidate scenes itself
//! (`step_plan::plan_without_settings`), do not import each other.

use floc_core::{Derived, Scene, SceneError};

use crate::step_plan::{plan_without_settings, StepPlan};

/// Validates `scene` whole: what it says ([`Scene::validate`]) and the step it can be run at
/// ([`StepPlan::new`]).
/// A scene labelled with named settings must also hold them ([`crate::settings::check`]).
pub fn validate(scene: &Scene) -> Result<(Derived, StepPlan), SceneError> {
    crate::settings::check(scene)?;
    plan_without_settings(scene)
}
