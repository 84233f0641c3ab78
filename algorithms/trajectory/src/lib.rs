//! Reference trajectories: thesis paths, waypoints, attitude test signals
