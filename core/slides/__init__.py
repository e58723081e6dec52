"""The seed slides as reference data: what they print (``printed``, transcribed, never
computed) kept apart from the math, and their two experiments recomputed by core's math
(``experiments``)."""
