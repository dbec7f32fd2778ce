//! Contact: deformable surfaces against rigid surfaces and against each other.
