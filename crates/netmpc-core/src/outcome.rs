//! (in progress: state machines and packets)
