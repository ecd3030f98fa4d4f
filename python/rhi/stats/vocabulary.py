"""The words of error bars and intervals, one spelling for tables and figures.

A figure's legend and a table's ``method`` column say what an interval is in the same
words, so that a reader matches them: the 95 % confidence interval of a mean (of
people: the uncertainty of the mean) and ±1 standard deviation (the spread of values:
for the robot, of its seeds, i.e. its simulated noise, not people).
"""

from __future__ import annotations

__all__ = ["CI95", "SD", "INDIVIDUALS"]

#: A 95 % confidence interval of a mean (Student's t on n − 1 degrees of freedom).
CI95 = "95 % CI of the mean"
#: Plus and minus one standard deviation.
SD = "±1 SD"
#: The legend entry of the participants' own values drawn under the means.
INDIVIDUALS = "individual participants"
