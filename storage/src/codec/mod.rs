//! Choosing and building a backend: "plan, then build" (STYLE.md).
//!
//! [`plan`] decides, for one enclosure and a [`CodecSpec`], every parameter
//! of the encoding — kept coefficients, quantisation step, bits, block
//! offsets — and records the exact bytes and the slack it will have. The
//! [`Plan`] is a plain serialisable value that prints (`Display`). [`encode`]
//! then produces the stored function ([`AnyFunction`]) from the plan.
//!
//! "No more than the scene needs": with a slack target ([`Target::Slack`])
//! the planner returns the *smallest* encoding (in serialised bytes) whose
//! one-sided slack meets the target on every cell; with a byte or
//! coefficient budget it returns the smallest slack that fits.
//! [`plan_budget`] spreads a byte budget over many functions by greedy
//! marginal gain.
//!
//! # Slack
//! The one-sided slack of a stored function at a cell is `upper − hi`
//! (and, two-sided, `lo − lower`). For cell-constant backends it is exact
//! (evaluated at the cell centre); for the harmonic backend, whose answer
//! varies inside a cell, it is the proved bound
//! `f̂(t_c) + dev_c + up − hi_c` (see the harmonic backend's module docs), which is
//! ≥ the slack at every angle of the cell.

//!
//! # Files
//! - `spec`: what the caller asks for ([`CodecSpec`], [`Target`], parsing);
//! - `choice`: what the planner decided ([`Plan`], [`PlanChoice`]);
//! - `dispatch`: the stored function of any backend ([`AnyFunction`]) and
//!   the build of a plan ([`encode`]);
//! - `outcome`: judging a built candidate against the target;
//! - `dense`: the dense planners (bits, merging, Rice and range coding);
//! - `search`: the scan over the compressed backends' parameters;
//! - `planner`: [`plan`], which sends each spec to its planner;
//! - `budget`: [`plan_budget`], a byte budget over many functions.

pub(crate) mod budget;
pub(crate) mod choice;
pub(crate) mod dense;
pub(crate) mod dispatch;
pub(crate) mod outcome;
pub(crate) mod planner;
pub(crate) mod search;
pub(crate) mod spec;
