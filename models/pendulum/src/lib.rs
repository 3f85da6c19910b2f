//! pendulum-fmu
