//! Prism's CPU render core (in progress).
