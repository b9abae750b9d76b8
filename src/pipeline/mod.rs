//! The pipeline engine: YAML specs with grids (`spec`), the stage DAG (`graph`), blake3 stage
//! keys (`key`), the content-addressed cache (`store`) and executors (`exec`).
