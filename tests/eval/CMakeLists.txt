# Tests of headwarp::eval. None yet.
