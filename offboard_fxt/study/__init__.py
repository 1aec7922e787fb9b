"""The study: every controller over a grid of vehicles (``offboard-fxt study``).

:mod:`~offboard_fxt.study.grid` (the axes, vehicles, planes, flights, chunks),
:mod:`~offboard_fxt.study.tuning` (each controller's gains from the vehicle, one rule per
family), :mod:`~offboard_fxt.study.metrics` (a flight's metrics), :mod:`~offboard_fxt.study.run`
(the chunks through the campaign executor, the table), :mod:`~offboard_fxt.study.maps`,
:mod:`~offboard_fxt.study.claims`, :mod:`~offboard_fxt.study.cli`. The flights themselves are
:mod:`offboard_fxt.flights.single` and :mod:`offboard_fxt.flights.batch`.
"""
