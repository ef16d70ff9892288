# headwarp::gmm: see docs/ARCHITECTURE.md. Not built yet.
