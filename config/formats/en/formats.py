"""One way of writing dates on every page (issue 17): "10 Mar 2026", "10 Mar 2026 07:30".

Day, month name and year: no day/month order to guess between an agency's and a consultant's habits.
Django's own English formats ("March 10, 2026", "Mar. 10, 2026, 7:30 a.m.") are replaced by these through
``FORMAT_MODULE_PATH`` in config/settings.py; templates write ``|date`` and ``|date:"DATETIME_FORMAT"``.
"""

DATE_FORMAT = "j M Y"
DATETIME_FORMAT = "j M Y H:i"
SHORT_DATE_FORMAT = "j M Y"
SHORT_DATETIME_FORMAT = "j M Y H:i"
TIME_FORMAT = "H:i"
MONTH_DAY_FORMAT = "j M"
YEAR_MONTH_FORMAT = "M Y"
