# Tests of headwarp::features. None yet.
