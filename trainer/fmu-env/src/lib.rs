//! fmu-env
