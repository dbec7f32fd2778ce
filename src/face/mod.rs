//! The procedural face–lip model: mesh, sets, fibres, teeth.
