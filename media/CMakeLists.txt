# headwarp::media: see docs/ARCHITECTURE.md. Not built yet.
