# Tests of headwarp::media. None yet.
