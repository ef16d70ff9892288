# Tests of headwarp::gmm. None yet.
