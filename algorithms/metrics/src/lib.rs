//! Tracking, transient, effort and timing metrics
