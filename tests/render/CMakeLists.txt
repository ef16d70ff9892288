# Tests of headwarp::render. None yet.
