//! Vehicle dynamics: the thesis plant, the full plant, the mixer and RK4
