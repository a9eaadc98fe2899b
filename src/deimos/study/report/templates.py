"""Every sentence the report and the README block print, in one place.

Each template is ``str.format``-ed by :mod:`deimos.study.report.sections` (``report.md``) or
:mod:`deimos.study.report.claims` (the claims, in ``report.md`` and the README block) with
numbers already formatted; the roles of the methods (``{baseline}``, ``{method}``) and the cells
come from :mod:`deimos.study.definition`.
"""

from __future__ import annotations

# report.md: the paper's tables
TITLE = "# Study report: {study}"
INTRO = ("Per run and cell, the evaluation series got a rolling average (window 5) and the last "
         "10 values were summed (paper, app. 7.2.3); mean ± SE over seeds. Crashes: the sum of "
         "10 rolled crash counts. Rewards: the sum of 10 rolled goal rewards, each a fraction of "
         "its maximum (0 to 1), so a reward column runs from 0 to 10.")
WARNINGS = "## Warnings"
LEFT_OUT = "runs with fewer than {min_points} points in a cell are left out of it"
RUNS = "## Runs and code"
RUNS_TEXT = ("Per method, its runs (each folder with a `config.json`; finished: those with "
             "`done.json`), the runs the study's PLAN.md plans (- without one), their seeds and "
             "the commits that trained them (from each `config.json`; `(dirty)`: the tree had "
             "uncommitted edits).")
RUNS_HEADER = "| method | runs (finished) | planned | seeds | commits |"
CELL = "## terrain {terrain}, T = {period} s"
ROBUST = "## Robust statistics (crashes)"
ROBUST_TEXT = ("IQM over seeds with a 95 % bootstrap CI (none for a single seed); P(improvement) "
               "= P(reference has fewer crashes than the method) with reference `{reference}`.")
BOXPLOT = "The paper aggregate of crashes over seeds, one box per method and cell:"

# report.md: per run
PER_RUN = "## Per run: crashes against goal reward"
PER_RUN_TEXT = ("Each run's paper aggregate of crashes per cell, and of each group's goal reward "
                "(0 to 10) as the run's mean over the cells (all rows: `table_runs.csv`). A "
                "method whose runs crash less only where they also track less is slower, not "
                "safer; the figure plots crashes against goal reward per cell, one point per "
                "run. The last columns: the run's training terrain level (0 to 9), its mean over "
                "the last 10 % of iterations, and the iteration of its lowest level (when the "
                "run started to walk its goals: see the terrain section).")
CORRELATION_TEXT = ("Pearson r of crashes with goal reward over each method's runs, per cell "
                    "(`table_correlations.csv`; needs 3 runs). Near +1: the method's runs that "
                    "track more crash more.")

# report.md: crashes at equal tracking
EQUAL_TRACKING = "## Crashes at equal tracking"
EQUAL_TRACKING_TEXT = (
    "Per cell, a straight line of crashes on the goal rewards ({groups}) fitted to every "
    "evaluation point of `{baseline}`'s runs; per run, the mean residual of its points: crashes "
    "per evaluation above (+) or below (−) what `{baseline}`'s runs have at the same goal "
    "rewards; then mean ± SE over runs. Each `{baseline}` run is measured against the line of "
    "the other `{baseline}` runs, so that its residual is out of sample like every other "
    "method's. Difference: against `{baseline}`'s mean residual, SEs combined (the line's own "
    "uncertainty is not in it); 95 % interval: percentile bootstrap of the difference, "
    "resampling the method's and `{baseline}`'s runs with replacement and refitting the line "
    "each time ({reps} resamples; only for methods with two runs or more, and {min_baseline} "
    "`{baseline}` runs or more), so the line's uncertainty is in it; raw difference: the same "
    "for crashes per evaluation without the line, over all of each run's evaluation points (not "
    "only the last 14 of the paper's aggregate). A method that crashes less only because its "
    "runs track less (e.g. learned later) has a raw difference but none at equal tracking. The "
    "line is straight: where the early, standing policies (few crashes, low reward) bend the "
    "true relation, it misfits them. Inside range: the share of a method's points within "
    "`{baseline}`'s range of every reward, where the line does not extrapolate.")
UNDETERMINED = "{baseline}'s points do not determine the line"

# report.md: before the tail
EARLY = "## Before the tail: when the runs start to walk (terrain {terrain}, T = {period} s)"
EARLY_TEXT = ("Each run's evaluations before the last {points}, which the paper's aggregate "
              "reads, at each iteration: crashes, then each group's goal reward as a fraction of "
              "its maximum (0 to 1; {groups}). A policy that still stands has few crashes and a "
              "low reward; one that has begun to walk its goals has more of both. Every cell: "
              "`table_early.csv`.")

# report.md: final policy
FINAL = "## Final policy (5x env-steps per cell)"
FINAL_TEXT = ("Each run's final policy, evaluated once per cell with `final_eval_factor` (5) "
              "times the cell's env-steps: crashes are that evaluation's count, rewards the mean "
              "goal reward as a fraction of its maximum (0 to 1); mean ± SE over seeds.")

# report.md: training logs
TRAINING = "## Training curves"
TRAINING_TEXT = ("Per PPO iteration, mean ± SE band over seeds: crashes per 1 000 training "
                 "env-steps and the mean goal-matching reward per group of the interaction "
                 "windows closed in that iteration.")
TERRAIN = "## Training terrain level"
TERRAIN_TEXT = ("The training curriculum's mean terrain level (0 to 9) per iteration, mean ± SE "
                "over seeds; the table: each run's mean over its last 10 % of iterations, then "
                "mean ± SE over seeds. The evaluation's `medium` preset uses curriculum levels "
                "{medium} (of 0–9), `easy` lower ones ({easy}) and `hard` higher ones ({hard}): "
                "compare them with the levels reached to see whether a method trained on the "
                "terrain it is judged on. The level falls while the robots cannot yet walk their "
                "goals (every level starts above 0) and rises once they can: the iteration of "
                "its lowest value says when a run started to walk.")
FEAR = "## Fear-network diagnostics"
FEAR_TEXT = ("Per DEIMOS variant over training, mean ± SE over seeds: (a) ROC AUC of the fear "
             "network on the buffer it was just trained on and on the newly closed interactions "
             "before training on them (held out); (b) the share of candidates passing the "
             "threshold and of goal changes where none passed (fallback); (c) the mean fear of "
             "the chosen goals against the mean over all scored candidates; (d) the crash "
             "fraction of the chosen interactions (labelled closed windows) against the "
             "{baseline} runs' at the same iteration (it reads 1.0 early in every run: before T "
             "has passed only crashed windows can close). The fear is the network's ranking of "
             "goals, not a calibrated crash probability. The table: each run's mean over its "
             "last 10 % of iterations, then mean ± SE over seeds.")
THRESHOLDS = "## The fear at other thresholds"
THRESHOLDS_TEXT = ("Each run's fear networks, from its checkpoints, rescored at other thresholds "
                   "(`deimos.study.grid.rescore`, kept by `deimos collect` as `{csv}`): at "
                   "the decision points of the FIFO, the share of candidates passing τ, of "
                   "decision points where none does (fallback: a uniform goal) and of those "
                   "where some do and some do not (mixed: the only ones where the choice is not "
                   "uniform); and the state share of the fear's variance (near 1: the fear tells "
                   "where the robot is in danger more than which next goal is). Each run's mean "
                   "over the checkpoints of its last {tail:.0%} of iterations, then mean ± SE "
                   "over seeds.")
THRESHOLDS_METHOD = "`{method}` ({seeds}; state share of the fear's variance {share}):"
FEAR_MAPS = "## Fear maps over training"
FEAR_MAPS_TEXT = ("One row per checkpoint (evenly spread over training), one map per kind of "
                  "state met in a 3 s rollout of that checkpoint's policy on the medium preset "
                  "(standing on flat ground, stairs up, stairs down, mid-gait on rough ground): "
                  "the fear network's F(s, g, g') over next goals vx x vy, the other goal dims at "
                  "the centre (`deimos fear-map`, docs/play.md). Each map has its own colour "
                  "scale: the fear is the network's ranking of goals, not a calibrated crash "
                  "probability. Beside each map, the network's ROC AUC on the buffer saved with "
                  "the checkpoint.")
CLAIMS = "## The paper's claims"
CLAIMS_TEXT = ("The claims of the paper's appendix 7.3 judged on this study, as the README's "
               "Results block shows them (`deimos report STUDY --readme README.md`).")

# The claims (report.md's last section and the README block)
BLOCK_BEGIN = ("{begin} (generated by `{command}` in the README's folder; edit the code, "
               "`src/deimos/study/report/`, not this block) -->")
SO_FAR = ("So far **{n_baseline} seeds of `{baseline}` and {n_method} of `{method}`** have "
          "{done}{others}{unfinished}")
COMPLETE = ("All **{total} runs of the plan** have finished: {n_baseline} seeds of `{baseline}` "
            "and {n_method} of `{method}`{others}")
"""The block's opening once every method has exactly its planned runs, all finished."""
FINISHED = ("{opening} ([{report}]({report}) has every number). {terrain_title} terrain, "
            "crashes as the paper aggregates them, mean ± SE over seeds, beside the paper's "
            "{table}:")
FINISHED_ONLY = "{opening} ([{report}]({report}) has every number)."
UNFINISHED = ("; {runs} {verb} not finished (no `done.json`), so {pronoun} numbers may "
              "still change")
DONE = {True: "finished", False: "been evaluated"}
"""The block's verb: every run counted has finished, or some have not."""
FINISHED_OTHER = "{n} of `{method}`"
PAPER_HERE = "{method} here (n)"
PAPER_THERE = "{method}, paper (n = {seeds})"
BOXPLOT_LINK = "![Per cell, the paper aggregate of crashes per seed, one box per method]({path})"
IQM_LINE = ("{cell_title}: IQM {method} {iqm_method}, {baseline} {iqm_baseline}; "
            "P({method} has fewer crashes than {baseline}) = {p}.")
IQM = "{iqm:.1f} (95 % CI [{low:.1f}, {high:.1f}])"
OTHERS = "The other methods there: {methods}{commits}."
OTHER = ("`{name}` {mse} (n = {n}; runs {runs}; P({method} has fewer crashes than "
         "`{name}`) = {p})")
CLAIMS_HEAD = ("The paper's claims (verdicts: two-sided Welch test over runs at α = {alpha}, the "
               "complete permutation test of the difference of means beside it; a claim about a "
               "secondary cell is read at Holm's p over the {secondary} secondary cells{family}; "
               "an ordering refuted the other way is *opposite to the paper*; \"nearly the "
               "same\": within ± {margin:.0%} of Uniform's mean by two one-sided tests):")
CLAIMS_FAMILY = ", the {n} orderings of the primary cell at Holm's p over the {n}"
NO_PLAN = ("Pre-registration: no pre-registered plan (the study's folder has no PLAN.md), so "
           "every verdict below was read after the runs.")
PLAN = ("Pre-registration: the study's PLAN.md (primary cell {primary}, Holm over {secondary} "
        "secondary cells, verdicts read at the planned counts: {seeds}). Departures from it: "
        "{departures}.")
NO_DEPARTURE = "none"
MAIN_CELL = ("Main cell, {cell_text}: crashes as the paper aggregates them, mean ± SE over "
             "seeds (n; in {label}'s column, n of its planned runs), {earlier} beside {label} "
             "and the paper's {table} ({earlier}'s verdicts{others}: [{report}]({report})):")
MAIN_CELL_OTHERS = ", and its {methods}, which {label} does not run"
MAIN_CELL_ALONE = ("Main cell, {cell_text}: crashes as the paper aggregates them, mean ± SE "
                   "over seeds (n, or n of those planned), beside the paper's {table}:")
MAIN_CELL_COLUMN = "{label}: {setting}"
MAIN_CELL_NONE = "none yet ({count})"
MAIN_CELL_HEADER = "| method | {columns} | paper (n = {seeds}) |"
HERE = "here"
PROGRESS = ("Under way: the runs evaluated at {cell_text} so far are {runs}{waiting}"
            "{unfinished}{report}.")
PROGRESS_REPORT = " ([{report}]({report}) has every number so far)"
PROGRESS_OF = "`{method}` {n} of the planned {of}"
PROGRESS_RUNS = "`{method}` {n} (not in the plan)"
PROGRESS_COUNT = "`{method}` {n}"
PROGRESS_PLANNED = "`{method}` ({of})"
PROGRESS_WAITING = "; none yet of {methods}"
NO_RUNS = "none"
SHORT_ONE = "{methods} has {n} runs there"
SHORT_EACH = "{methods} each have {n} runs there"
PROGRESS_NO_PLAN = ("No claim is judged until {short}; no plan was "
                    "pre-registered (the study's folder has no PLAN.md).")
PROGRESS_PLAN = ("Pre-registered in [PLAN.md]({plan}) (primary cell {primary}; departures "
                 "from it: {departures}): its verdicts are read at the planned counts, and none "
                 "is computed until {short}.")
COMMITS_NONE = "Code: no run here records the commit that trained it."
COMMITS_ONE = "Code: every run here was trained by {commit}."
COMMITS_MANY = ("Code: the runs come from {groups}; each verdict, sweep and other-methods line "
                "whose methods' runs differ in code says so.")
COMMITS_GROUP = "{commit} ({methods})"
COMMITS_AND = " and "
COMMIT = "commit {commit}"
DIRTY_COMMIT = " with uncommitted edits"
NO_COMMIT = "no recorded commit"
COMPARES_COMMITS = "; it compares {groups}"
PROVISIONAL = "; {text}"
DIFFERENCE = ("{first} − {second}: {difference:+.1f}, Welch 95 % CI [{low:+.1f}, {high:+.1f}], "
              "p = {p:.2f}")
HOLM_P = {"secondary": ", Holm's p over the {family} secondary cells {p:.2f}",
          "primary": ", Holm's p over the {family} orderings of the primary cell {p:.2f}"}
PERMUTATION = "; {kind} permutation p = {p:.2f}"
PERMUTATION_KIND = {True: "exact", False: "Monte-Carlo"}
LEAN = {"paper": "; the point estimate is on the paper's side, its test does not separate it "
                 "from 0",
        "opposite": "; the point estimate is opposite to the paper's, its test does not "
                    "separate it from 0",
        "none": ""}
LEARNING_FLAG = ("; a later walker crashed less (Spearman ρ = {rho:+.2f}, p = {p:.2f}, over the "
                 "{runs} {pooled} runs, walk start against crashes here), so this may measure "
                 "learning speed")
VERDICT = "{outcome} at {seeds}"
SEEDS_TWO = "{n_subject} seeds of {subject}, {n_other} of {other}"
CLAIM = {
    "safer": ("- DEIMOS has fewer crashes than Uniform on medium terrain at T = 2 s, with a "
              "smaller SE: *{verdict}* ({subject} {x}, {other} {y}; {difference}{permutation}"
              "{lean}; DEIMOS's SE is the {se}; runs: {subject} {runs_x}; {other} {runs_y})"
              "{flag}."),
    "easy": ("- Uniform has fewer crashes than DEIMOS on easy terrain (T = 2 s; paper: {subject} "
             "{paper_x}, {other} {paper_y}): *{verdict}* ({subject} {x}, {other} {y}; "
             "{difference}{permutation}{lean})."),
    "canonical": ("- `{subject}` crashes more than every other method in every cell (paper: "
                  "≈ 10 k crashes everywhere): *{verdict}* (significantly more in {higher} of "
                  "{total} method-and-cell comparisons uncorrected, {higher_holm} with Holm over "
                  "the {total}; significantly fewer in {lower} with Holm over the {total}, "
                  "{lower_raw} uncorrected; its highest run anywhere: {worst:.1f})."),
    "uniform-safer": ("- Uniform has fewer crashes than DEIMOS on medium terrain at T = 2 s "
                      "(paper: {subject} {paper_x}, {other} {paper_y}): *{verdict}* ({subject} "
                      "{x}, {other} {y}; {difference}{permutation}{lean}; runs: {subject} "
                      "{runs_x}; {other} {runs_y}){flag}."),
    "rnd-safer": ("- RND has fewer crashes than DEIMOS on medium terrain at T = 2 s (paper: "
                  "{subject} {paper_x}, {other} {paper_y}): *{verdict}* ({subject} {x}, {other} "
                  "{y}; {difference}{permutation}{lean}; runs: {subject} {runs_x}; {other} "
                  "{runs_y}){flag}."),
    "tracking": ("- DEIMOS's goal rewards are nearly the same as Uniform's (medium, T = 2 s, 0 "
                 "to 10): *{verdict}* ({groups})."),
}
CLAIM_GROUP = "{group}: {subject} {x}, {other} {y}, {outcome}"
NOT_EVALUATED = {
    "canonical": ("- `{subject}` crashes more than every other method in every cell (paper: "
                  "≈ 10 k crashes everywhere): *not evaluated* (it needs >= 2 runs of it and of "
                  "another method in one cell; it has {seeds} so far)."),
    "easy": ("- Uniform has fewer crashes than DEIMOS on easy terrain (T = 2 s; paper: {subject} "
             "{paper_x}, {other} {paper_y}): *not evaluated* (it needs >= 2 runs of each at "
             "{cell})."),
    "rnd-safer": ("- RND has fewer crashes than DEIMOS on medium terrain at T = 2 s (paper: "
                  "{subject} {paper_x}, {other} {paper_y}): *not evaluated* (it needs >= 2 runs "
                  "of each at {cell})."),
}
NOT_RUN = "- `{subject}` crashes more than every other method: *not run yet*."
SWEEP = ("The τ sweep (DEIMOS's rule at each threshold tried; {cell_text}, against {baseline}'s "
         "{mse}, two-sided Welch at α = {alpha} each, uncorrected): {points}. Significantly "
         "fewer crashes than {baseline} at {fewer} of the {tested} tested, more at {more} "
         "(uncorrected); with Holm over the {tested}, fewer at {fewer_holm}, more at "
         "{more_holm}{commits}.")
SECONDARY = ("The paper's other cells (secondary; {method} − {baseline} crashes, Welch 95 % CI "
             "unadjusted, p, then Holm's p over the {n}): {cells}. Significantly different in "
             "{raw} of {n} uncorrected, {holm} of {n} with Holm; the point estimate's sign is "
             "the paper's in {same} of {n}{commits}.")
SECONDARY_CELL = ("{cell_text} {difference:+.1f} [{low:+.1f}, {high:+.1f}], p = {p:.2f}, Holm "
                  "{p_holm:.2f} (paper {paper:+.1f})")
SWEEP_POINT = "τ = {tau:g} (`{method}`) {mse} (n = {n}{runs}; {judged})"
SWEEP_WORDS = {"holds": "fewer", "opposite to the paper": "more"}
SWEEP_NO_DIFFERENCE = "no significant difference"
SWEEP_ONE_RUN = "one run: no test"
SWEEP_NO_SPREAD = "no spread: no test"
POWER = ("Power at {cell_text} (normal approximation, two-sided α = {alpha}, with the spreads so "
         "far: SD {sd_b:.0f} for {baseline} over {n_b} runs, {sd_m:.0f} for {method} over "
         "{n_m}): {n0} seeds each find a difference of {found0:.0f} crashes ({pct0:.0f} % of "
         "{baseline}'s {mean_b:.0f}) with 80 % power, {n1} seeds each {found1:.0f} "
         "({pct1:.0f} %); the paper's relative difference ({sign}{paper:.0f} %, "
         "{paper_crashes:.0f} crashes here) is found with {power0:.0f} % power at {n0} seeds "
         "and {power1:.0f} % at {n1} (`python bench/study_power.py {study}` for other "
         "counts).{interval}")
POWER_INTERVAL = (" Against the paper's ratio ({method} at {ratio_pct:.0f} % of {baseline}'s "
                  "crashes), the Welch {level:g} % CI of {method} − {ratio:.2f} × {baseline} "
                  "there, [{low:+.1f}, {high:+.1f}], {reading} (a reading beside the plan's "
                  "verdicts, not one of them).")
POWER_READING = {
    "within": "holds 0: the paper's ratio is not ruled out",
    "short": "lies above 0: a reduction as large as the paper's is ruled out at α = {alpha}",
    "beyond": "lies below 0: a larger reduction than the paper's, at α = {alpha}"}
"""Where the paper's method crashes less than its baseline (the quad-arm's Table 2)."""
POWER_READING_INCREASE = {
    "within": "holds 0: the paper's ratio is not ruled out",
    "short": "lies below 0: an increase as large as the paper's is ruled out at α = {alpha}",
    "beyond": "lies above 0: a larger increase than the paper's, at α = {alpha}"}
"""Where the paper's method crashes more than its baseline (the quad's Table 5)."""
POWER_NO_CRASHES = ("Power at {cell_text}: {baseline}'s {n_b} runs did not crash there, so a "
                    "relative difference (the paper's {sign}{paper:.0f} %) is no number of "
                    "crashes and no power is computed.")
EQUAL = ("At equal tracking (report, \"Crashes at equal tracking\"), two forms: the line fit "
         "(crashes per evaluation against Uniform's line at the same goal rewards, bootstrap "
         "95 % over runs) and an ANCOVA over runs (each run's paper aggregate of crashes ~ "
         "method + {groups} reward, OLS, 95 % t-interval of the method's coefficient). Each "
         "interval is read as *safer at equal tracking* where it lies below 0, *no lead at "
         "equal tracking* only where it holds 0 and excludes the raw difference, else *not "
         "resolved*; a cell's reading is the forms' where they agree, else not resolved:")
EQUAL_CELL = ("{cell_text}: line fit {difference} {ci} against a raw {raw} per evaluation "
              "({line_reading}), {ancova} ({ancova_reading}): *{reading}*")
ANCOVA_FIT = "ANCOVA {difference:+.1f} [{low:+.1f}, {high:+.1f}] against a raw {raw:+.1f}"
NO_ANCOVA = "ANCOVA not determined by the runs so far"
"""Where the runs do not determine the fit (no more runs than its coefficients)."""
EQUAL_KEPT = ", {kept:.0f} % of the raw lead kept by the line fit"
"""Only where the raw lead is at least twice its SE: a share of a lead that may be 0 is noise."""
EQUAL_REST = "the other cells {low:+.1f} to {high:+.1f}"
EQUAL_EXCLUDING = "intervals that exclude 0: {cells}"
NO_INTERVAL = "(no bootstrap interval)"
TRAINED = ("How the runs trained (report, \"Training terrain level\" and \"Fear-network "
           "diagnostics\"; each run's mean over its last 10 % of iterations, then mean ± SE "
           "over seeds; the curriculum turns, from demoting to promoting, at its lowest level, "
           "when a run starts to walk its goals; `{preset}` evaluates levels {levels} of 0–9; pass "
           "and fallback: the shares of candidates over τ and of goal changes with none):")
TRAINED_HEADER = ("| method | runs | curriculum turn, iteration (range) | training terrain "
                  "level | {fear} |")
TURNED = "{turned} of {seeds} turned"
BEFORE_TAIL = ("Before the tail (report, \"Before the tail\"; {cell_text}): the runs' base reward "
               "(0 to 1) and crashes at each earlier evaluation, median (lowest–highest); a "
               "policy that still stands has a low reward and few crashes:")
LEARNING = ("Learning stage (report, \"Learning stage\"; {cell_text}): Spearman ρ of a run's "
            "walk start (training base tracking first above {walk_tracking}; runs that did not "
            "log it, as v1's, their curriculum turn) with its crashes: {walk}. Tail trend over the "
            "last {share:.0f} % of each run's iterations (converged: the rolled crashes within "
            "± {band:.0f} % of their mean and no rising Theil–Sen trend): {trends}.")
LEARNING_WALK = "{method} {rho:+.2f} (p = {p:.2f}, {runs} runs)"
LEARNING_TREND = "{method} converged in {converged} of {runs}, rising in {rising}"
ANCOVA_TEXT = ("ANCOVA over runs (`table_ancova.csv`): per cell and method, ordinary least "
               "squares of each run's paper aggregate of crashes on an intercept, an indicator "
               "of the method and the run's paper aggregates of the {groups} rewards, over the "
               "method's and `{baseline}`'s runs; the method's coefficient (crashes above "
               "`{baseline}`'s at the same rewards) with its SE and 95 % t-interval, beside the "
               "raw difference of means.")
LEARNING_SECTION = "## Learning stage (terrain {terrain}, T = {period} s)"
LEARNING_TEXT = ("Per run (`table_learning.csv`): its walk start (the first iteration whose "
                 "training base tracking, `train/base_tracking`, passes {walk_tracking}; a run "
                 "that did not log it, as v1's, gives its curriculum turn, as in the terrain "
                 "section; - where it has not walked or turned), its paper "
                 "aggregate of crashes, and the tail-trend check over the last {share:.0f} % of "
                 "its iterations: the rolled crashes' (window 5) largest departure from their "
                 "mean there, as a share of it (*within* at most {band:.0f} %), and the Theil–Sen "
                 "slope of the crashes per evaluation in crashes per 100 iterations with its 95 % "
                 "interval (*rising* where it lies above 0). Below it, Spearman's ρ of walk start "
                 "with crashes (`table_walk.csv`; exact p up to {exact} runs): a significantly "
                 "negative ρ says the runs that walked later crashed less, so a difference of "
                 "crashes may measure learning speed.")
CORRELATIONS = ("Per run, how crashes follow tracking (report, \"Per run\"; Pearson r over a "
                "method's runs, lowest to highest over the cells): {parts}.")
CORRELATION = "against {group} tracking {ranges}"
MACHINE_TIME = ("Machine time: the {runs} finished runs took {machine:.1f} h ({run:.1f} "
                "run-hours; `{command}`: each run's own clock, a pair of runs at once counted "
                "once, stops over {gap:g} min left out).")
LONG_FINAL = (" The final evaluation{s} of {runs} took over {factor:g} times the runs' median "
              "of {median:.1f} min: {pronoun} may hold a stop, which no clock shows and which "
              "counts.")
