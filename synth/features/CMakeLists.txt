# headwarp::features: see docs/ARCHITECTURE.md. Not built yet.
