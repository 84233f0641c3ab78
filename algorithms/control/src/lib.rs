//! Position loop and attitude controllers (fallback PD, LMPC, FBL+LMPC, NMPC) as step functions
