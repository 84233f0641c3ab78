//! Kalman filter from noisy sensor readings to the state estimate
