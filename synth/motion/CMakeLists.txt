# headwarp::motion: see docs/ARCHITECTURE.md. Not built yet.
