"""One way to write a time: 24-hour, the hospital's time zone, the same words server-side
(dashboard.timefmt, the ``when`` filter) and in the browser (static/dashboard/time.js)."""

import datetime
from pathlib import Path

import pytest
from django.conf import settings
from django.template import Context, Template
from django.test import override_settings
from django.utils import timezone

from dashboard import timefmt
from tests.browser import start_chromium, stop_chromium

TIME_JS = Path(settings.BASE_DIR) / "static" / "dashboard" / "time.js"
UTC = datetime.UTC
# Summer and winter in London, a single-digit day, midnight and the last second of a day.
MOMENTS = [
    datetime.datetime(2026, 7, 4, 13, 27, 44, tzinfo=UTC),
    datetime.datetime(2026, 12, 16, 13, 27, 44, tzinfo=UTC),
    datetime.datetime(2026, 3, 29, 0, 59, 59, tzinfo=UTC),
    datetime.datetime(2026, 9, 1, 23, 0, 0, tzinfo=UTC),
]


@override_settings(TIME_ZONE="Europe/London")
def test_the_server_writes_times_24_hour_in_the_hospitals_time_zone():
    summer = MOMENTS[0]
    assert timefmt.full(summer) == "4 Jul 2026 14:27:44"
    assert timefmt.clock(summer) == "14:27:44"
    assert timefmt.day(summer) == "4 Jul 2026"
    assert timefmt.full(MOMENTS[1]) == "16 Dec 2026 13:27:44"
    assert timefmt.full(MOMENTS[3]) == "2 Sep 2026 00:00:00"


def test_relative_times_read_in_words():
    now = MOMENTS[1]
    ago = [timefmt.ago(now - datetime.timedelta(seconds=s), now) for s in (3, 45, 190, 7300)]
    assert ago == ["just now", "45 s ago", "3 min ago", "2 h ago"]
    assert timefmt.ago(now - datetime.timedelta(days=3), now) == "3 days ago"


@override_settings(TIME_ZONE="Europe/London")
def test_the_when_filter_writes_a_time_element():
    html = Template("{% load rna %}{{ t|when }} {{ t|when:'clock' }} {{ t|when:'ago' }}").render(
        Context({"t": MOMENTS[0]})
    )
    assert '<time datetime="2026-07-04T13:27:44+00:00">4 Jul 2026 14:27:44</time>' in html
    assert ">14:27:44</time>" in html
    assert 'data-ago title="4 Jul 2026 14:27:44"' in html


def test_a_typed_day_or_moment_reads_as_written_or_iso():
    assert timefmt.parse_day("14 Mar 1941") == datetime.date(1941, 3, 14)
    assert timefmt.parse_day("1941-03-14") == datetime.date(1941, 3, 14)
    assert timefmt.parse_day("31 Feb 2026") is None
    assert timefmt.parse_moment("16 Dec 2026 09:30") == datetime.datetime(2026, 12, 16, 9, 30)
    assert timefmt.parse_moment("2026-12-16T09:30") == datetime.datetime(2026, 12, 16, 9, 30)
    assert timefmt.parse_moment("12/16/2026, 9:30 AM") is None


@pytest.mark.parametrize("zone", ["Europe/London", "UTC", "America/New_York"])
def test_the_browser_writes_exactly_what_the_server_writes(zone):
    playwright, browser = start_chromium()
    try:
        page = browser.new_page()
        page.set_content(f'<html data-time-zone="{zone}"><body></body></html>')
        page.add_script_tag(path=str(TIME_JS))
        with override_settings(TIME_ZONE=zone), timezone.override(zone):
            for moment in MOMENTS:
                iso = moment.isoformat()
                browser_words = page.evaluate(
                    "iso => [RNATime.full(iso), RNATime.clock(iso), RNATime.day(iso)]", iso
                )
                server_words = [timefmt.full(moment), timefmt.clock(moment), timefmt.day(moment)]
                assert browser_words == server_words, (zone, iso)
            now = MOMENTS[1]
            for seconds in (3, 45, 190, 7300, 3 * 86400):
                then = now - datetime.timedelta(seconds=seconds)
                assert page.evaluate(
                    "([then, now]) => RNATime.ago(then, new Date(now).getTime())",
                    [then.isoformat(), now.isoformat()],
                ) == timefmt.ago(then, now)
    finally:
        stop_chromium(playwright, browser)
