//! What a run records of its collisions: each event as it goes into
//! `events.csv`, and the running totals (docs/model.md section 7).

use crate::collision::outcome::FrictionRegime;
use serde::Serialize;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    Agglomeration,
    FrictionSliding,
    FrictionNonSliding,
    /// `collision.ghost`: a contact counted, with no outcome applied.
    Ghost,
}

impl Outcome {
    pub fn name(&self) -> &'static str {
        match self {
            Outcome::Agglomeration => "agglomeration",
            Outcome::FrictionSliding => "friction_sliding",
            Outcome::FrictionNonSliding => "friction_non_sliding",
            Outcome::Ghost => "ghost",
        }
    }
}

impl From<FrictionRegime> for Outcome {
    fn from(r: FrictionRegime) -> Self {
        match r {
            FrictionRegime::Sliding => Outcome::FrictionSliding,
            FrictionRegime::NonSliding => Outcome::FrictionNonSliding,
        }
    }
}

/// One collision, as it goes into `events.csv`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct CollisionEvent {
    pub time: f64,
    pub step: u64,
    pub id1: u32,
    pub id2: u32,
    pub d1: f64,
    pub d2: f64,
    /// Normal relative velocity u = G . n at contact, m/s (> 0 approaching).
    pub normal_velocity: f64,
    /// Tangential relative speed |G - u n|, m/s.
    pub tangential_velocity: f64,
    pub critical_velocity: f64,
    pub outcome: Outcome,
    /// For agglomerations: the surviving id and its new diameter.
    pub survivor: Option<u32>,
    #[serde(deserialize_with = "number_or_nan")]
    pub diameter_after: f64,
}

/// Running totals over the run.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, serde::Deserialize)]
pub struct Counts {
    pub collisions: u64,
    pub agglomerations: u64,
    pub friction_collisions: u64,
    pub friction_sliding: u64,
    pub friction_non_sliding: u64,
    /// `paper` mode: eq. (1) draws, one per encounter of approaching particles.
    pub paper_draws: u64,
    /// `paper` mode: trajectory contacts that eq. (1)'s RN < P_c turned down.
    pub paper_rejected_contacts: u64,
    /// Trajectory modes: contacts of the straight paths where the particles
    /// themselves were not approaching; no collision.
    pub touches_without_approach: u64,
    /// `stochastic` mode: pair tests whose P_12 exceeded 1.
    pub p12_above_one: u64,
    /// `collision.ghost`: contacts counted (also in `collisions`), with no outcome.
    pub ghost_contacts: u64,
}

/// A number, or NaN where JSON holds `null` (serde_json writes NaN so).
fn number_or_nan<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    use serde::Deserialize;
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}
