# headwarp::model: see docs/ARCHITECTURE.md. Not built yet.
