# Tests of headwarp::motion. None yet.
