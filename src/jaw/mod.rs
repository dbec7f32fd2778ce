//! The mandible: a rigid body on the TMJ path with a bite stop and line muscles.
