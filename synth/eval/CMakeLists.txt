# headwarp::eval: see docs/ARCHITECTURE.md. Not built yet.
