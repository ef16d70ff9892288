# Tests of headwarp::model. None yet.
