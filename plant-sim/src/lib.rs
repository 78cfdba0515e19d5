//! The ZonoReach plant simulator (integration of the true nonlinear dynamics arrives with the
//! closed-loop issue).
