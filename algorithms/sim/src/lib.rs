//! In-process closed loop wiring the same step functions the services use
