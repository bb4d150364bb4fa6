"""Pure, batched kinematic simulator: walls, differential drive, motors, sensors, engine."""
