# Tests of headwarp::baseline. None yet.
