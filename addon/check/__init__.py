"""The closed loop, ``dltlab check``: scene -> Blender camera -> targets -> render ->
detection -> DLT estimate, decomposition, refinement -> comparison with the camera
Blender rendered -> report.

* ``observe``   detections (or true projections) of the scene's targets in the render;
* ``analysis``  DLT, every decomposition, the collinearity refinement, against the truth;
* ``report``    the report dict (it owns its keys), the pass rule, report.md;
* ``overlay``   overlay.png: detections and magnified residual vectors on the render;
* ``loop``      the stages in order (``run_check``, ``check_steps``), with staged outputs.
"""
