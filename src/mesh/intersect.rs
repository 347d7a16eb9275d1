//! PLACEHOLDER — self-intersection audit (output work).
