"""``dltlab score``: a user's own detections, calibration, poses and DLT files graded against a dataset's truth."""
