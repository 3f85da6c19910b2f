//! Hopper
