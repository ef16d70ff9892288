# Tests of headwarp::study. None yet.
