"""The docs tests' Markdown reader finds the prose's numbers, links and anchors as documented."""

from markdown_text import anchors, checked, links, numbers, prose


def test_numbers_keep_minus_signs_and_skip_words_dates_hashes_and_ranges() -> None:
    text = ("At −2.82 [-8.07, +3.23] on 2026-12-21 at 813c5b8, `deimos-tau0.3` and tau0.3, "
            "seeds 2-9 and 120–186, 13e6 steps, 10 %, 409.9.")
    assert numbers(text) == ["-2.82", "-8.07", "3.23", "2", "9", "120", "186", "10", "409.9"]
    assert checked(numbers(text)) == ["-2.82", "-8.07", "3.23", "120", "186", "10", "409.9"]


def test_prose_drops_code_comments_and_links() -> None:
    text = ("Kept 11.5 [a link 12.5](x.md#y-13) `code 14.5` <!-- 15.5 -->\n"
            "```bash\ndeimos study --steps 16.5\n```\n![alt 17.5](img.png) kept 18.5\n")
    assert numbers(prose(text)) == ["11.5", "18.5"]
    assert links(text) == ["x.md#y-13", "img.png"]
    assert links("[over\ntwo lines](a.md) `[in code](b.md)`") == ["a.md"]


def test_anchors_follow_githubs_rule() -> None:
    text = ("# Top\n## When DEIMOS's runs learn (the study's 5 + 5 runs)\n"
            "```\n# not a heading\n```\n")
    assert anchors(text) == {"top", "when-deimoss-runs-learn-the-studys-5--5-runs"}
