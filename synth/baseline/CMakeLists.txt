# headwarp::baseline: see docs/ARCHITECTURE.md. Not built yet.
