//! Dashboard model and view: 3D trajectories, time plots, metric tables (off-screen and browser)
