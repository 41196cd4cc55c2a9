"""Progress bars (tqdm) of long work: shown on a terminal or when asked, never in pipes and logs."""

from hoap3_walk.progress import counter, progress, seconds_bar


def test_a_bar_is_drawn_when_asked_and_every_item_still_comes(capsys):
    items = list(progress(range(50), desc="worlds", total=50, unit="world", enabled=True))
    assert items == list(range(50))
    err = capsys.readouterr().err
    assert "worlds: 100%" in err and "50/50" in err and "world" in err


def test_no_bar_in_a_pipe(capsys):
    assert list(progress(iter("abc"), desc="reading")) == ["a", "b", "c"]  # pytest's stderr is not a terminal
    assert capsys.readouterr().err == ""
    assert counter(desc="recorded") is None


def test_a_counter_counts_without_a_total(capsys):
    bar = counter(desc="recorded", enabled=True)
    bar.update(1234)
    bar.close()
    assert "recorded:1234msg" in capsys.readouterr().err.replace(" ", "")


def test_a_bar_of_seconds_shows_tenths_when_asked_and_is_closed_at_the_end(capsys):
    with seconds_bar(True, total=12.34, desc="walk.mcap") as bar:
        assert bar.total == 12.3
        bar.n = 6.2
        bar.refresh()
    assert bar.disable or bar.n == 6.2
    err = capsys.readouterr().err
    assert "walk.mcap:  50%" in err and "6.2/12.3 s" in err
    with seconds_bar(False, total=12.34, desc="walk.mcap") as none:
        assert none is None
    assert capsys.readouterr().err == ""
