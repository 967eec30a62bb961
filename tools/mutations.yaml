# Known, plausible errors that the fast tests must catch (tools/mutation_check.py).
#
# Each entry: the file (from the repository root), the exact text to replace (it must occur
# exactly once), the replacement, what the error breaks, and the test files (or test ids)
# that guard it. The check applies each to a copy of the tree, runs those tests with the
# fast subset's marker (-m "not tui and not slow") and wants them to fail. Add an entry when
# a bug is fixed or a test is written for a property: the list grows with the code.

# ---- dynamics: Eq. (1)-(6) -----------------------------------------------------------------
- name: sign of (Iy - Ix) p q in Eq. (6)
  file: auvtui/model/dynamics.py
  old: "fN = -(Iy - Ix) * p * q"
  new: "fN = (Iy - Ix) * p * q"
  breaks: the rigid-body yaw moment
  tests: [tests/model/test_physics.py]

- name: sign of m w p in Eq. (2)
  file: auvtui/model/dynamics.py
  old: "fY = -m * u * r + m * w * p"
  new: "fY = -m * u * r - m * w * p"
  breaks: the rigid-body sway force
  tests: [tests/model/test_physics.py]

- name: K_vdot at (Y, p_dot) instead of (K, v_dot) in Eq. (1)
  file: auvtui/model/dynamics.py
  old: 'AddedMass("K_vdot", 2, 0, 4)'
  new: 'AddedMass("K_vdot", 0, 2, 4)'
  breaks: the mass matrix
  tests: [tests/model/test_physics.py]

- name: pitch restoring moment with the wrong sign in Eq. (5)
  file: auvtui/model/dynamics.py
  old: "fM = -mgh * np.sin(theta)"
  new: "fM = mgh * np.sin(theta)"
  breaks: the hydrostatic pitch moment (the vehicle is unstable in pitch)
  tests: [tests/model/test_physics.py]

# ---- regressors: Eq. (8)-(9) ---------------------------------------------------------------
- name: Y_rr regressor r^2 instead of r |r|
  file: auvtui/model/dynamics.py
  old: "r * np.abs(r),  # Y_rr"
  new: "r * r,  # Y_rr"
  breaks: the quadratic yaw-rate sway force (same sign both ways)
  tests: ["tests/ident/test_identify.py::test_each_term_has_the_papers_regressor"]

- name: Y_vr regressor without the sign of v
  file: auvtui/model/dynamics.py
  old: "np.sign(v) * V * np.abs(r),  # Y_vr"
  new: "V * np.abs(r),  # Y_vr"
  breaks: the cross-flow sway force Y_v|r|
  tests: ["tests/ident/test_identify.py::test_each_term_has_the_papers_regressor"]

# ---- derivatives ---------------------------------------------------------------------------
- name: fourth-order central difference divided by 6 h instead of 12 h
  file: auvtui/ident/equation.py
  old: "x[:-4]) / (12 * h)"
  new: "x[:-4]) / (6 * h)"
  breaks: every acceleration of derivatives central (twice too large)
  tests: ["tests/ident/test_identify.py::test_central_differences_beat_the_paper_forward_differences"]

- name: Savitzky-Golay derivative without the sample interval
  file: auvtui/ident/equation.py
  old: "acc = savgol_filter(V, win, order, deriv=1, delta=h,"
  new: "acc = savgol_filter(V, win, order, deriv=1, delta=1.0,"
  breaks: every acceleration of derivatives savgol (per sample, not per second)
  tests: ["tests/ident/test_identify.py::test_savgol_handles_noise_better_than_paper"]

- name: prime accelerations scaled by L / U instead of L / U^2
  file: auvtui/ident/equation.py
  old: "acc_scale = np.column_stack([L / U**2, L / U**2,"
  new: "acc_scale = np.column_stack([L / U, L / U,"
  breaks: v_dot' and w_dot' (the left side of the sway and heave equations)
  tests: ["tests/ident/test_identify.py::test_equation_7_balances_exactly_with_true_coefficients"]

# ---- Eq. (7): the known terms moved to the left --------------------------------------------
- name: Eq. (7) restoring terms with the mean surge instead of each sample's
  file: auvtui/ident/equation.py
  old: "U = data.U if speed is None else speed"
  new: "U = float(np.mean(data.U)) if speed is None else speed"
  breaks: m' g h / U^2 when the surge varies (roll and pitch equations)
  tests: ["tests/ident/test_varying_surge.py::test_restoring_terms_of_eq_7_use_each_samples_own_surge", "tests/ident/test_varying_surge.py::test_varying_surge_recovers_every_coefficient"]

# ---- replay (the output-error model flown on a record's inputs) ----------------------------
- name: replay's RK4 weights k3 counted as k2
  file: auvtui/sim/replay.py
  # the general kernel (the one the guarding test flies), not the seed model's fast path
  old: "k4, surge)\n        for i in range(_NX):\n            x[i] = x[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])"
  new: "k4, surge)\n        for i in range(_NX):\n            x[i] = x[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k2[i] + k4[i])"
  breaks: the replay's integration (first order instead of fourth)
  tests: ["tests/sim/test_replay.py::test_a_replay_step_is_rk4_on_the_dense_numpy_right_hand_side"]

- name: replay's mid-step surge taken at the step's start
  file: auvtui/sim/replay.py
  old: "um = 0.5 * (IN[k, 0] + IN[k + 1, 0])"
  new: "um = IN[k, 0]"
  breaks: the replay of a record whose surge varies
  tests: ["tests/sim/test_replay.py::test_a_replay_step_is_rk4_on_the_dense_numpy_right_hand_side"]

- name: fast path's RK4 weights k3 counted as k2
  file: auvtui/sim/replay.py
  # the seed model's default 5-DOF path (its four stages in one loop body)
  old: "x[i] = x[i] + dt / 6.0 * (K[0, i] + 2.0 * K[1, i] + 2.0 * K[2, i] + K[3, i])"
  new: "x[i] = x[i] + dt / 6.0 * (K[0, i] + 2.0 * K[1, i] + 2.0 * K[1, i] + K[3, i])"
  breaks: the replay's integration on the default path (every refinement flight)
  tests: ["tests/sim/test_replay.py::test_a_replay_step_is_rk4_on_the_dense_numpy_right_hand_side"]

- name: roll rate of the Euler-angle kinematics with the wrong sign of r cos(phi)
  file: auvtui/model/dynamics.py
  old: "phid = p + (q * sphi + r * cphi) * sth / cth"
  new: "phid = p + (q * sphi - r * cphi) * sth / cth"
  breaks: every flight's roll angle (the simulator's, the replays', the refinement's without x and y)
  tests: ["tests/model/test_physics.py::test_kinematics_are_the_rotation_and_euler_rate_matrices"]

- name: the flights without x and y keep x_dot
  file: auvtui/sim/replay.py
  old: "                K[s, 5] = 0.0"
  new: "                K[s, 5] = 1.0"
  breaks: x of the refinement's flights (it must stay at its start)
  tests: ["tests/sim/test_replay.py::test_a_flight_without_x_and_y_keeps_every_other_state_to_the_bit"]

- name: a task's timing taken as the whole loop's order reversed
  file: auvtui/executor.py
  old: "timings.extend(t for _, t in pairs)"
  new: "timings.extend(t for _, t in reversed(pairs))"
  breaks: the per-task timings of the executor benchmark (each seed's own worker and CPU)
  tests: ["tests/test_executor.py::test_each_task_is_timed_where_it_ran_in_the_order_of_its_arguments"]

- name: a Dask task's allocator left returning every block above 128 kB
  file: auvtui/executor.py
  old: "libc.mallopt(M_MMAP_THRESHOLD, TASK_MMAP_THRESHOLD)"
  new: "libc.mallopt(M_MMAP_THRESHOLD, GLIBC_MMAP_THRESHOLD)"
  breaks: a Dask worker's refits (every flight and Jacobian page-faulted afresh, 11-15 % more CPU)
  tests: ["tests/test_executor.py::test_a_worker_whose_malloc_returns_every_block_keeps_them_while_a_task_runs"]

# ---- output-error refinement ---------------------------------------------------------------
- name: output-error residuals weighted by 1/sigma^2 instead of 1/sigma
  file: auvtui/ident/refine/windows.py
  old: "weight = np.array([1.0 / sigmas[c] for c in options.channels])"
  new: "weight = np.array([1.0 / sigmas[c] ** 2 for c in options.channels])"
  breaks: the cost's scale (not about 1 at the noise floor) and the channels' balance
  tests: ["tests/ident/test_refine.py::test_small_refinement_sits_at_the_noise_floor_with_the_truth_in_its_intervals"]

- name: normalized cost over N instead of N/2
  file: auvtui/ident/refine/solver.py
  old: "return self.cost / (0.5 * self.n_residuals) if self.n_residuals else math.nan"
  new: "return self.cost / self.n_residuals if self.n_residuals else math.nan"
  breaks: the figure that says whether the fit reached the noise floor (about 1 there)
  tests: ["tests/ident/test_refine.py::test_small_refinement_sits_at_the_noise_floor_with_the_truth_in_its_intervals"]

# ---- uncertainty ---------------------------------------------------------------------------
- name: coloured-residual lag one e-folding instead of ten
  file: auvtui/ident/uncertainty.py
  old: "return int(min(cap, max(2, 10 * first)))"
  new: "return int(min(cap, max(2, first)))"
  breaks: intervals too narrow for coloured residuals
  tests: ["tests/ident/test_refine.py::test_the_correction_lag_is_ten_times_the_residuals_1_over_e_lag", "tests/ident/test_refine.py::test_sandwich_inflates_for_ar1_residuals_like_the_variance_of_a_mean"]

- name: sandwich middle factor without the degrees-of-freedom correction
  file: auvtui/ident/uncertainty.py
  old: "r = autocovariance(e, L) * dof"
  new: "r = autocovariance(e, L)"
  breaks: the white-residual limit (s^2 over n, not n - p)
  tests: ["tests/ident/test_refine.py::test_sandwich_equals_the_textbook_covariance_for_white_residuals"]

- name: 95 % interval with the 90 % quantile
  file: auvtui/ident/uncertainty.py
  old: "Z95 = 1.959963984540054"
  new: "Z95 = 1.6448536269514722"
  breaks: every interval and the identifiability verdicts
  tests: ["tests/ident/test_refine.py::test_interval_rule"]

# ---- units ---------------------------------------------------------------------------------
- name: a knot as a statute mile per hour
  file: auvtui/units.py
  old: "KNOT = 1852.0 / 3600.0"
  new: "KNOT = 1609.344 / 3600.0"
  breaks: every speed given in knots
  tests: [tests/test_units.py]

- name: log rates in deg/s read as rad/s
  file: auvtui/logs/channels.py
  old: '"rate": {"rad/s": 1.0, "deg/s": DEG},'
  new: '"rate": {"rad/s": 1.0, "deg/s": 1.0},'
  breaks: every log channel of angular rate given in deg/s
  tests: ["tests/logs/test_logs_csv.py::test_columns_units_and_scale"]

# ---- logs: unwrap, resampling, quaternions -------------------------------------------------
- name: heading unwrapped in the file's unit (degrees) before the conversion
  file: auvtui/logs/condition.py
  old: "values = _check_heading(values, tw, unit, s, i0, src)"
  new: "values = _check_heading(values / factor, tw, unit, s, i0, src) * factor"
  breaks: a heading logged in degrees that wraps at +-180
  tests: ["tests/logs/test_logs_csv.py::test_heading_unwrapped"]

- name: a slower channel's interpolated values counted as measurements by the output error
  file: auvtui/ident/refine/windows.py
  old: "        x[~mask] = np.nan"
  new: "        x[~mask] = x[~mask]"
  breaks: a 10 Hz DVL on a 50 Hz grid weighted as 50 Hz data in the refinement (v's cost 2.6)
  tests: ["tests/ident/test_multirate.py::test_output_error_counts_a_slower_channel_at_its_own_samples"]

- name: the residual bootstrap drawing a slower channel's residuals from every grid sample
  file: auvtui/ident/refine/solver.py
  old: "    if own.all():\n        return e[pick]"
  new: "    if True:\n        return np.nan_to_num(e)[pick]"
  breaks: the Monte Carlo noise of a 10 Hz DVL on a 50 Hz grid (diluted by the zeros between)
  tests: ["tests/ident/test_multirate.py::test_the_residual_bootstrap_redraws_a_slower_channels_own_samples"]

- name: the default grid at the coarsest fitted channel's rate
  file: auvtui/logs/grid.py
  old: "    finest = min(intervals[c] for c in used)"
  new: "    finest = max(intervals[c] for c in used)"
  breaks: a multi-rate bag's IMU averaged down to its DVL's 10 Hz
  tests: ["tests/logs/test_logs_rates.py::test_the_default_grid_comes_from_the_rates_and_is_said"]

- name: the grid instant of a slower channel's sample off by one
  file: auvtui/logs/condition.py
  old: "    k = np.rint(pos)"
  new: "    k = np.floor(pos + 1.0)"
  breaks: the instants at which a 10 Hz DVL is fitted and validated
  tests: ["tests/logs/test_logs_bag.py::test_bag_channels_on_one_grid"]

- name: validation fit % of a slower channel at every grid sample
  file: auvtui/evaluate/validate.py
  old: "    return fit_percent(*_at(sampled_at(measured, name), measured[name], yhat))"
  new: "    return fit_percent(measured[name], yhat)"
  breaks: the fit % of a 10 Hz DVL compared with its interpolation on a 50 Hz grid
  tests: ["tests/ident/test_multirate.py::test_validation_fit_is_taken_at_a_slower_channels_own_samples"]

- name: resampling's straight line taken the wrong way round its centre
  file: auvtui/data/resample.py
  old: "fitted = xm + slope * (g - tm)"
  new: "fitted = xm + slope * (tm - g)"
  breaks: averaging of a channel faster than the grid (jittered stamps)
  tests: [tests/data/test_resample.py]

- name: quaternion pitch with the wrong sign of z x
  file: auvtui/logs/baglog.py
  old: "theta = np.arcsin(np.clip(2.0 * (w * y - z * x), -1.0, 1.0))"
  new: "theta = np.arcsin(np.clip(2.0 * (w * y + z * x), -1.0, 1.0))"
  breaks: pitch from an orientation quaternion at any heading and roll
  tests: ["tests/logs/test_logs_frames.py::test_attitude_conversion_is_the_rotation_for_any_attitude"]

# ---- simulated measurement -----------------------------------------------------------------
- name: commands sampled by floor instead of round on the logging grid
  file: auvtui/sim/measurement.py
  old: "idx = np.clip(np.round((t_log - result.t[0]) / result.dt)"
  new: "idx = np.clip(np.floor((t_log - result.t[0]) / result.dt)"
  breaks: a logged sample paired with the previous step's commands
  tests: ["tests/sim/test_measurement.py::test_commands_are_sampled_at_the_logging_instants"]

- name: quantization rounds down
  file: auvtui/sim/measurement.py
  old: "y = np.round(y / q) * q"
  new: "y = np.floor(y / q) * q"
  breaks: a biased quantized channel
  tests: ["tests/sim/test_measurement.py::test_rate_latency_and_quantization"]

# ---- ITTC figures and fit % ----------------------------------------------------------------
- name: tactical diameter taken along the initial heading
  file: auvtui/evaluate/ittc.py
  old: "td = at180[1]"
  new: "td = at180[0]"
  breaks: the tactical diameter (the advance at 180 deg instead)
  tests: ["tests/evaluate/test_ittc.py::test_ideal_circle_figures"]

- name: fit % against the signal, not its deviation from the mean
  file: auvtui/evaluate/ittc.py
  old: "dev = p - p.mean(axis=0)"
  new: "dev = p"
  breaks: every validation fit % of a signal with a non-zero mean
  tests: ["tests/evaluate/test_ittc.py::test_fit_percent_basics"]

# ---- conditioning --------------------------------------------------------------------------
- name: noise level from the MAD without the Gaussian scale
  file: auvtui/data/conditioning.py
  old: "MAD_SCALE = 1.4826"
  new: "MAD_SCALE = 1.0"
  breaks: every estimated noise level (and the despike threshold)
  tests: ["tests/ident/test_refine.py::test_noise_level_from_second_differences", tests/data/test_conditioning.py]

- name: residual blocks rounded to the nearest sample count
  file: auvtui/ident/refine/options.py
  old: "return max(1, math.ceil(block_s / dt - 1e-9))"
  new: "return max(1, round(block_s / dt))"
  breaks: the 0.1 s residual blocks at 25 Hz (0.08 s, a quarter more rows)
  tests: [tests/ident/test_refine.py]

# ---- torpedo terms, term-set candidates, the equation error's added mass --------------------
- name: N_vv regressor v^2 instead of v V
  file: auvtui/model/dynamics.py
  old: "        v * V,  # N_vv  (Prestero's N_v|v|)"
  new: "        v * v,  # N_vv  (Prestero's N_v|v|)"
  breaks: the cross-flow yaw moment
  tests: [tests/model/test_extra_terms.py]

- name: replaced rate damping not reported as 0
  file: auvtui/ident/identify.py
  old: "                coefs[name] = replaced_result(name, by, dof, reference, truth)"
  new: "                pass"
  breaks: constant_rate_damping flies the prior's K_p, M_q, N_r beside K_p0, M_q0, N_r0
  tests: [tests/ident/test_structures.py]

- name: term-set groups not added to the session's extra_terms
  file: auvtui/ident/decisions.py
  old: "        groups = tuple(options.extra_terms) + tuple(g for g in self.groups if g not in options.extra_terms)"
  new: "        groups = tuple(options.extra_terms)"
  breaks: the cross-flow and constant-rate-damping candidates
  tests: [tests/ident/test_structures.py]

- name: the equation error estimates the yaw row's own inertia
  file: auvtui/ident/identify.py
  old: 'EE_INERTIA_ROWS = ("K", "M")'
  new: 'EE_INERTIA_ROWS = ("K", "M", "N")'
  breaks: N_rdot trades against the yaw coefficients (scale of the equation)
  tests: [tests/ident/test_structures.py]

- name: a candidate with an impossible mass matrix stops the comparison
  file: auvtui/evaluate/candidates.py
  old: "            except InputError:  # e.g. a hybrid's added mass: a mass matrix not positive definite"
  new: "            except ZeroDivisionError:  # e.g. a hybrid's added mass: a mass matrix not positive definite"
  breaks: decisions on logs where a hybrid combines two added-mass estimates
  tests: [tests/evaluate/test_candidates.py]

- name: the one-standard-error rule of the candidate decision ignores the score's spread
  file: auvtui/evaluate/candidates.py
  old: "    near = [top] + [s for s in rivals if top.score - s.score <= score_se(top, s)]"
  new: "    near = [top] + [s for s in rivals if top.score - s.score <= 0.0]"
  breaks: a richer candidate chosen for a mean lead smaller than its paired standard error
  tests: [tests/evaluate/test_candidates.py]

# ---- latency and intervals -----------------------------------------------------------------
- name: a moved deflection read by linear interpolation of its samples, not on the servo path
  file: auvtui/sim/inputs.py
  old: "if shift and logged is not None and np.shape(logged) == D.shape:"
  new: "if False:"
  breaks: the latency of a deflection (the column 7 % short, the fit biased)
  tests: [tests/sim/test_inputs.py, tests/ident/test_latency.py]

- name: the servo path read at t - tau instead of t + tau
  file: auvtui/sim/inputs.py
  old: "IN[:, 1 + j], INM[:-1, 1 + j] = servo_shifted(column, float(record.dt), *servo, shift)"
  new: "IN[:, 1 + j], INM[:-1, 1 + j] = servo_shifted(column, float(record.dt), *servo, -shift)"
  breaks: the direction of a deflection's latency
  tests: [tests/sim/test_inputs.py]

- name: output-error intervals from the sandwich alone, below the white ones
  file: auvtui/ident/uncertainty.py
  old: "return np.where(np.isfinite(white) & (white > se), white, se).astype(float)"
  new: "return se.astype(float)"
  breaks: the intervals on white residuals (0.8 x too narrow)
  tests: ["tests/ident/test_refine.py::test_intervals_on_white_residuals_are_not_narrower_than_the_white_ones"]

# ---- decisions: the prior's guard ----------------------------------------------------------
- name: the chosen model is the best mean even where it falls below the prior
  file: auvtui/evaluate/candidates.py
  old: "    win, top = choose(kept)"
  new: "    win, top = choose(table_scores)"
  breaks: the promise that the chosen model is never more than 1 point below the prior on a log
  tests: [tests/evaluate/test_candidates.py]

- name: the guard compares against the prior's fit without the margin
  file: auvtui/evaluate/candidates.py
  old: "return [s for s in scores if below_prior(s, prior) <= PRIOR_MARGIN]"
  new: "return [s for s in scores if below_prior(s, prior) <= 0.0]"
  breaks: the 1-point margin (any candidate a little below the prior on one log is left out)
  tests: [tests/evaluate/test_candidates.py]

- name: the guard over every scored channel
  file: auvtui/evaluate/candidates.py
  old: "            if channel not in GUARD_CHANNELS:"
  new: "            if channel not in CHANNELS:"
  breaks: a noisy small channel (v) of one log vetoes a model better everywhere else
  tests: [tests/evaluate/test_candidates.py]

- name: the uninformative coefficients held all at once
  file: auvtui/ident/refine/pruning.py
  old: "        _, i = min(bad)\n        out.append(names[keep.pop(i)])"
  new: "        return tuple(out + [names[keep[i]] for _, i in bad])"
  breaks: a coefficient collinear with absent terms is held with them (Y_vv 20-28 % off at 10 Hz)
  tests: ["tests/ident/test_pruning.py"]

- name: the intervals of the coefficients left ignore those held
  file: auvtui/ident/refine/pruning.py
  old: "    ix = np.ix_(keep, keep)\n    unc = covariance_of("
  new: "    ix = np.ix_(range(len(sandwich.A)), range(len(sandwich.A)))\n    keep = list(range(len(sandwich.A)))\n    unc = covariance_of("
  breaks: backward elimination judges every step on the full fit's intervals (one-shot again)
  tests: ["tests/ident/test_pruning.py"]

- name: the first fit starts at the prior on simulated records too
  file: auvtui/ident/refine/solver.py
  old: "at_prior = options.start_at_prior and any(r.is_log for r in records)"
  new: "at_prior = options.start_at_prior"
  breaks: own-model figures (a fit started at the truth that made the data)
  tests: ["tests/ident/test_refine.py::test_the_start_at_the_prior_is_for_logs_only"]

- name: every coefficient starts at its equation-error estimate
  file: auvtui/ident/refine/solver.py
  old: "        if k in options.start_prior:\n            theta_eq[j]"
  new: "        if False:\n            theta_eq[j]"
  breaks: heave and pitch from horizontal zigzags start at noise around zero (the flat valley)
  tests: ["tests/ident/test_refine.py::test_a_start_the_equation_error_cannot_tell_from_zero_is_the_priors"]

# ---- speed: short cuts that must keep every bit -------------------------------------------
- name: a zero median's sign taken from the partition
  file: auvtui/data/order.py
  old: "    return mid if mid != 0.0 else float(np.median(a))"
  new: "    return mid"
  breaks: numpy.median's bits (0 against -0.0) where the middle values are zeros of both signs
  tests: [tests/data/test_order.py]

- name: line ends counted past the bytes read
  file: auvtui/logs/csvlog.py
  old: "            chunk = view[i : min(i + _COUNT_CHUNK, n)]"
  new: "            chunk = view[i : i + _COUNT_CHUNK]"
  breaks: the row count of a file's last block (stale bytes of the block before it)
  tests: [tests/logs/test_logs_csv_parsers.py]

- name: the noise estimate's rounding term always skipped
  file: auvtui/data/conditioning.py
  old: "    if mad >= q / float(np.sqrt(12.0)):"
  new: "    if mad >= 0.0:"
  breaks: the rounding noise q / sqrt(12) of a quantized channel
  tests: [tests/data/test_conditioning.py]

- name: OpenMP threads left spinning
  file: auvtui/sim/jitcache.py
  old: '    environ["OMP_WAIT_POLICY"] = "PASSIVE"'
  new: '    environ["OMP_WAIT_POLICY"] = "ACTIVE"'
  breaks: the CPU of every refinement (idle threads spin after each short parallel call)
  tests: [tests/sim/test_jitcache.py]

- name: the block-by-block sandwich without its degrees-of-freedom factor
  file: auvtui/ident/uncertainty.py
  old: "    return A, B * dof, ss, n, int(max_lag)"
  new: "    return A, B, ss, n, int(max_lag)"
  breaks: the refinement's intervals 1-2 % narrower than the sandwich's
  tests: ["tests/ident/test_refine.py::test_the_sandwich_summed_block_by_block_is_the_sandwich"]

- name: the refit's restart from corrected start states dropped when it ends a hair above
  file: auvtui/ident/refine/solver.py
  old: "            if after < before + 1.0:"
  new: "            if after < before:"
  breaks: the intervals and residuals of a refit linearised at start states many sigma off
  tests: ["tests/evaluate/test_design.py::test_the_basis_is_the_refinements_information_on_noisy_data"]

# ---- strip cross-flow: the integrals, the replaced terms, the estimated extent --------------
- name: strip integral's sign aft of the pivot point taken from the bow
  file: auvtui/model/dynamics.py
  old: "    g_hi, g_lo = np.sign(s_hi), np.sign(s_lo)"
  new: "    g_hi, g_lo = np.sign(s_hi), np.sign(s_hi)"
  breaks: the cross-flow drag when the pivot point lies on the hull (zigzags)
  tests: [tests/model/test_extra_terms.py]

- name: vertical-plane cross-flow w + x q instead of w - x q
  file: auvtui/model/dynamics.py
  old: "    zh, mh = strip_integrals(w, -q, 0.5 * length)"
  new: "    zh, mh = strip_integrals(w, q, 0.5 * length)"
  breaks: the heave cross-flow and its pitch moment (Z_cf, M_cf)
  tests: [tests/model/test_extra_terms.py]

- name: strip cross-flow does not replace N_rr
  file: auvtui/ident/termsets.py
  old: "        \"N_rr\": \"N_cf\",\n"
  new: ""
  breaks: the polynomial r|r| fitted beside the strip integral it is part of
  tests: [tests/ident/test_structures.py]

- name: strip cross-flow extent not estimated
  file: auvtui/ident/identify.py
  old: "    return float(found.x) if found.success and found.fun <= crit[j] else float(STRIP_EXTENTS[j])"
  new: "    return 1.0"
  breaks: a hull whose cross-flow length is not the prior's L (PVS's 1.6 m REMUS against 1.33 m)
  tests: [tests/ident/test_structures.py]

- name: the replay's accelerations integrate the strip terms over L, not the extent
  file: auvtui/sim/replay.py
  old: "        float(phys[10]),"
  new: "        float(phys[6]),"
  breaks: the model accelerations of a vehicle with cross_flow_extent != 1
  tests: [tests/ident/test_structures.py]

- name: the strip extent not carried by the sway-yaw group of a hybrid
  file: auvtui/evaluate/candidates.py
  old: "        return \"Y\""
  new: "        return \"c\""
  breaks: a hybrid with the strip terms of one candidate and the extent of none
  tests: [tests/evaluate/test_candidates.py]
