"""``texgen test DIR`` (DESIGN §25): a suite of scenes and approved frames, rendered here or
on a service, compared with ``renderer.compare``, reported as JUnit XML and a static HTML
page. ``suite`` reads the directory, ``local`` / ``remote`` run a case, ``reports`` writes
the reports, ``runner`` ties them together (the command's exit codes: 0 pass, 1 fail, 2 bad
input)."""
