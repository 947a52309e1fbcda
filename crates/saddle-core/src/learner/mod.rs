//! The online zero-sum-game learner (Algorithm 2, eqs 26-55).
