# Tests of headwarp::cli. None yet.
