# Smoke sweep: 6 short stops from 40 km/h, no ABS and slip control on three surfaces.
# Used by the tests; runs in a few seconds on two cores.
name: smoke
description: 6 short full-car stops from 40 km/h (none / slip_pid x dry, wet, snow)
base: ../dry_100kmh_no_abs.yaml
set:
  v0_kmh: 40
  sim.duration_s: 12
grid:
  control.kind: [none, slip_pid]
  road.surface: [dry_asphalt, wet_asphalt, snow]
