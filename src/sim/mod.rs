//! The simulated world: rapier3d physics, the differential-drive robot, the camera and its
//! renderers (`RayCaster` on the CPU; a wgpu renderer behind the `gpu` feature later).
