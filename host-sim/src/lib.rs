//! host-sim: the std side of the NCAP swimmer (MuJoCo, training, baking).
