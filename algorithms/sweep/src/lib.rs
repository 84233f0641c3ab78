//! Monte-Carlo sweeps (docs/robustness.md, 'Sweeps'): what sample i draws
//! ([`draw`]), the flights it flies with the same step functions as every
//! other runner ([`sample`]), and the statistics of the rows ([`summary`]),
//! computed from the rows alone so that merged shards give the same summary.

pub mod draw;
pub mod sample;
pub mod summary;

pub use draw::draw;
pub use sample::{Flown, Sample, SweepError, fly_samples};
pub use summary::{SummaryContext, summarize};
