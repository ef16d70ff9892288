# headwarp::render: see docs/ARCHITECTURE.md. Not built yet.
