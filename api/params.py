"""Path and query parameters with the bounds the database can hold.

Ids are INTEGER columns, 32-bit signed on PostgreSQL; a larger number from the network would
reach the driver and fail there (500, found by the fuzz test). Bounded here, it is a 422
naming the parameter, and the OpenAPI document publishes the range.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import Path, Query

MAX_ID = 2**31 - 1
"""The largest value of an INTEGER column on PostgreSQL (SQLite's are 64-bit)."""

StudyId = Annotated[int, Path(ge=1, le=MAX_ID, description="the study's id")]
RunNo = Annotated[int, Path(ge=1, le=MAX_ID, description="the run's number in its study")]
MeasurementId = Annotated[int, Path(ge=1, le=MAX_ID, description="the measured data set's id")]
DiscrepancyId = Annotated[int, Path(ge=1, le=MAX_ID, description="the investigation's id")]
ScheduleId = Annotated[int, Path(ge=1, le=MAX_ID, description="the schedule's id")]
Offset = Annotated[int, Query(ge=0, le=MAX_ID, description="items to skip")]
EventId = Annotated[int, Query(ge=0, le=MAX_ID, description="start after this event id")]
