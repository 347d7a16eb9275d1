//! PLACEHOLDER — EXR and PNG image output (renderer work).
