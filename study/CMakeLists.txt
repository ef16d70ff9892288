# headwarp::study: see docs/ARCHITECTURE.md. Not built yet.
