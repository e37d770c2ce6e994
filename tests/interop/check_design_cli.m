% The files of piezolink design and reduce checked against GNU Octave + control: lqr, dlqr (on
% Octave's c2d), kalman, the LQG controller from Octave's gains, hsvd and btamodred, on the models
% piezolink export wrote. check_design_cli(DIR) reads DIR/model.mat (AMM, 4 modes, undamped),
% DIR/damped.mat (the same with stiffness damping), DIR/fem.mat (reduced FEM, 8 elements, damped)
% and the design files run_design_cli.sh wrote; prints one line per check, exits 1 on a failure.
%
% The Riccati references are Octave's solvers on the realization balanced by Octave's balance
% (x = T xb, T a scaled permutation), mapped back: on the flexible link the states differ in scale
% by up to 1e4 and Octave on the raw matrices is off by about 1e-7 (printed beside).
function check_design_cli(dir)
  pkg load control
  d = load(fullfile(dir, 'model.mat'));
  g = load(fullfile(dir, 'damped.mat'));
  f = load(fullfile(dir, 'fem.mat'));
  nq = numel(d.dof_names);
  C = d.C;
  row = @(name) signal_row(d, name);
  % 1: the example of the documentation: theta = 1, tip = 1e4, torque = 1
  lqr_case(dir, 'lqr1', d, C' * diag([1 1e4 0]) * C, {'tau'}, 1, 0, 1e-8);
  % 2: five inputs, strain weighted, discrete (zero-order hold at 1 ms)
  lqr_case(dir, 'lqr2', d, C' * diag([1 1e4 10]) * C, {'tau', 'V1', 'V2', 'V3', 'V4'}, ...
           [1 1e-6 1e-6 1e-6 1e-6], 1e-3, 1e-8);
  % 3: a rate and a state weighted, the tip force among the inputs
  Q = row('theta')' * row('theta') + 10 * row('tip_dot')' * row('tip_dot') + 50 * row('q1')' * row('q1');
  lqr_case(dir, 'lqr3', d, Q, {'tau', 'F_tip'}, [1 1e-2], 0, 1e-8);
  % 4: the reduced FEM (stiffness damping 1e-5 s): ||A|| = 5e9, an ill-conditioned equation, where
  % Octave's own residual is 1e-5: checked to 1e-6
  Cf = f.C;
  lqr_case(dir, 'lqr4', f, Cf' * diag([1 1e4 zeros(1, rows(Cf) - 2)]) * Cf, {'tau'}, 1, 0, 1e-6);
  % 5, 6: Kalman filter, noise on the torque and the tip force, theta, tip and strain measured
  meas = {'theta', 'tip', 'strain'};
  kalman_case(dir, 'kalman1', d, {'tau', 'F_tip'}, [1e-2 1e-4], meas, [1e-6 1e-8 1e-6], 0);
  kalman_case(dir, 'kalman2', d, {'tau', 'F_tip'}, [1e-2 1e-4], meas, [1e-6 1e-8 1e-6], 1e-3);
  % 7, 8: LQG from theta and tip to the torque, continuous and discrete
  lqg_case(dir, 'lqg1', d, C' * diag([1 1e4 0]) * C, {'tau'}, 1, {'tau', 'F_tip'}, [1e-2 1e-4], ...
           {'theta', 'tip'}, [1e-6 1e-8], 0);
  lqg_case(dir, 'lqg2', d, C' * diag([1 1e4 0]) * C, {'tau'}, 1, {'tau', 'F_tip'}, [1e-2 1e-4], ...
           {'theta', 'tip'}, [1e-6 1e-8], 2e-3);
  % 9: balanced truncation of the damped model to order 6
  reduce_case(dir, 'reduced', g, 6);
  % 10: the full FEM (4 elements): Octave condenses the exported model itself (the electrical
  % rows of q'' with d'' = 0), solves lqr there and maps K back (Octave's lqr on the full matrices,
  % ||A||_1 = 2e21, fails: printed beside)
  full_fem_case(dir, 'lqr5', load(fullfile(dir, 'fem_full.mat')), 1e-8);
  printf('octave: design and reduce checks passed\n');
end

% The row on x = [q; q'] of a signal as piezolink names it: an output, its rate, a state.
function r = signal_row(m, name)
  nq = numel(m.dof_names);
  r = zeros(1, 2 * nq);
  k = find(strcmp(m.output_names, name));
  if ! isempty(k) r = m.C(k, :); return; end
  if numel(name) > 4 && strcmp(name(end-3:end), '_dot')
    k = find(strcmp(m.output_names, name(1:end-4)));
    if ! isempty(k) r(nq + 1:end) = m.C(k, 1:nq); return; end
  end
  k = find(strcmp(m.state_names, name));
  if isempty(k) check(0, 'signal %s: not an output or a state', name); end
  r(k) = 1;
end

function idx = input_index(m, names)
  idx = zeros(1, numel(names));
  for k = 1:numel(names) idx(k) = find(strcmp(m.input_names, names{k})); end
end

function [A, B] = plant(m, Ts)
  A = m.A; B = m.B;
  if Ts > 0
    [A, B] = ssdata(c2d(ss(m.A, m.B, m.C, m.D), Ts, 'zoh'));
  end
end

% Octave's regulator gain on the balanced realization, mapped back (and on the raw matrices).
function [K, K0] = octave_lqr(A, B, Q, R, Ts)
  [T, Ab] = balance(A);
  if Ts > 0 solve = @dlqr; else solve = @lqr; end
  K = solve(Ab, T \ B, T' * Q * T, R) / T;
  try
    K0 = solve(A, B, Q, R);
  catch
    K0 = NaN(size(K));
  end
end

function [L, L0] = octave_kalman(A, G, Cm, Qn, Rn, Ts)
  [T, Ab] = balance(A);
  mk = @(a, gg, c) ss(a, gg, c, zeros(rows(c), columns(gg)), Ts);
  [~, Lb] = kalman(mk(Ab, T \ G, Cm * T), Qn, Rn);
  L = T * Lb;
  try
    [~, L0] = kalman(mk(A, G, Cm), Qn, Rn);
  catch
    L0 = NaN(size(L));
  end
end

function e = rel(a, b)
  e = norm(a - b, 'fro') / norm(b, 'fro');
end

function lqr_case(dir, name, m, Q, inputs, r, Ts, tol)
  f = load(fullfile(dir, [name '.mat']));
  [A, B] = plant(m, Ts);
  idx = input_index(m, inputs);
  [Ko, K0] = octave_lqr(A, B(:, idx), Q, diag(r), Ts);
  K = f.K;
  others = setdiff(1:numel(m.input_names), idx);
  names_ok = isequal(f.state_names(:), m.state_names(:)) && isequal(f.input_names(:), m.input_names(:));
  zero_ok = all(all(K(others, :) == 0));
  e = rel(K(idx, :), Ko); e0 = rel(K(idx, :), K0);
  check(names_ok && zero_ok && e <= tol, ...
        '%s: %s of %d states, inputs %s: K against Octave %s (balanced) %.2g (to %.0e; Octave on the raw matrices: %.2g); names and zero rows ok', ...
        name, ifelse(Ts > 0, 'discrete', 'continuous'), rows(A), strjoin(inputs, ','), ...
        ifelse(Ts > 0, 'dlqr', 'lqr'), e, tol, e0);
end

function kalman_case(dir, name, m, noise, qn, meas, rn, Ts)
  f = load(fullfile(dir, [name '.mat']));
  [A, B] = plant(m, Ts);
  Cm = cell2mat(cellfun(@(s) signal_row(m, s), meas(:), 'UniformOutput', false));
  [Lo, L0] = octave_kalman(A, B(:, input_index(m, noise)), Cm, diag(qn), diag(rn), Ts);
  e = rel(f.L, Lo); e0 = rel(f.L, L0);
  names_ok = isequal(f.output_names(:), meas(:)) && isequal(f.state_names(:), m.state_names(:)) && f.Ts == Ts;
  check(names_ok && e <= 1e-8, '%s: %s, %d measurements: L against Octave kalman (balanced) %.2g (Octave raw: %.2g); names ok', ...
        name, ifelse(Ts > 0, 'discrete', 'continuous'), rows(Cm), e, e0);
end

function lqg_case(dir, name, m, Q, inputs, r, noise, qn, meas, rn, Ts)
  f = load(fullfile(dir, [name '.mat']));
  [A, B] = plant(m, Ts);
  Bw = B(:, input_index(m, inputs));
  Cm = cell2mat(cellfun(@(s) signal_row(m, s), meas(:), 'UniformOutput', false));
  Ko = octave_lqr(A, Bw, Q, diag(r), Ts);
  Lo = octave_kalman(A, B(:, input_index(m, noise)), Cm, diag(qn), diag(rn), Ts);
  Aco = A - Bw * Ko - Lo * Cm;
  eA = rel(f.Ac, Aco); eB = rel(f.Bc, Lo); eC = rel(f.Cc, -Ko);
  % the loop of plant and controller: x' = A x + Bw Cc xc, xc' = Bc Cm x + Ac xc
  p = eig([A, Bw * f.Cc; f.Bc * Cm, f.Ac]);
  stable = ifelse(Ts > 0, all(abs(p) < 1), all(real(p) < 0));
  ok = eA <= 1e-8 && eB <= 1e-8 && eC <= 1e-8 && all(all(f.Dc == 0)) && f.Ts == Ts && stable && ...
       isequal(f.inputs(:), meas(:)) && isequal(f.outputs(:), inputs(:)) && strcmp(f.state_names{1}, 'xhat_theta');
  check(ok, '%s: %s LQG, %d states: Ac, Bc, Cc against A - B K - L C, L, -K of Octave: %.2g, %.2g, %.2g; loop stable', ...
        name, ifelse(Ts > 0, 'discrete', 'continuous'), rows(A), eA, eB, eC);
end

function reduce_case(dir, name, m, order)
  f = load(fullfile(dir, [name '.mat']));
  sys = ss(m.A, m.B, m.C, m.D);
  hsv = hsvd(sys, 'alpha', f.alpha);
  eh = max(abs(f.hsv(:) - hsv(:)) ./ hsv(:));
  sysr = btamodred(sys, order, 'alpha', f.alpha);
  red = ss(f.A, f.B, f.C, f.D);
  w = logspace(-1, 4, 400);
  G0 = freqresp(sys, w); G1 = freqresp(red, w); G2 = freqresp(sysr, w);
  er = 0; gmax = 0; gerr = 0;
  for i = 1:numel(w)
    er = max(er, norm(G1(:, :, i) - G2(:, :, i)));
    gmax = max(gmax, norm(G0(:, :, i)));
    gerr = max(gerr, norm(G0(:, :, i) - G1(:, :, i)));
  end
  ns = numel(hsv); nexact = rows(m.A) - ns;
  bound = 2 * sum(hsv(order - nexact + 1:end));
  ok = numel(f.hsv) == ns && f.n_exact == nexact && rows(f.A) == order && eh <= 1e-8 && ...
       er <= 1e-8 * gmax && abs(f.bound - bound) <= 1e-8 * bound && gerr <= f.bound;
  check(ok, '%s: %d -> %d states (%d kept exactly): Hankel values against hsvd %.2g; against btamodred %.2g of max|G|; bound %.4g, grid error %.4g', ...
        name, rows(m.A), order, nexact, eh, er / gmax, f.bound, gerr);
end

function check(ok, fmt, varargin)
  msg = sprintf(fmt, varargin{:});
  if ok
    printf('octave: ok: %s\n', msg);
  else
    printf('octave: FAILED: %s\n', msg);
    exit(1);
  end
end

function full_fem_case(dir, name, m, tol)
  f = load(fullfile(dir, [name '.mat']));
  nq = numel(m.dof_names); n = 2 * nq;
  e = find(strncmp(m.dof_names, 'd', 1)); s = setdiff(1:nq, e);
  A21 = m.A(nq + 1:end, 1:nq); B2 = m.B(nq + 1:end, :);
  Fs = A21(e, e) \ A21(e, s); Fu = A21(e, e) \ B2(e, :);
  ns = numel(s); T = zeros(n, 2 * ns); S = zeros(n, columns(m.B));
  T(s, 1:ns) = eye(ns); T(nq + s, ns + 1:end) = eye(ns);
  T(e, 1:ns) = -Fs; T(nq + e, ns + 1:end) = -Fs; S(e, :) = -Fu;
  keep = [s, nq + s];
  Ar = m.A(keep, :) * T; Br = m.A(keep, :) * S + m.B(keep, :);
  Cr = m.C * T;
  Q = Cr' * diag([1 1e4 zeros(1, rows(Cr) - 2)]) * Cr;
  idx = input_index(m, {'tau'});
  Kr = octave_lqr(Ar, Br(:, idx), Q, 1, 0);
  K = zeros(1, n); K(keep) = Kr;
  try
    lqr(m.A, m.B(:, idx), m.C' * diag([1 1e4 zeros(1, rows(m.C) - 2)]) * m.C, 1); raw = 'solved';
  catch err
    raw = err.message;
  end
  err = rel(f.K(idx, :), K);
  check(err <= tol && all(f.K(idx, e) == 0) && all(all(f.K(setdiff(1:rows(f.K), idx), :) == 0)), ...
        '%s: full FEM of %d states, condensed to %d: K against Octave lqr (balanced) on its own condensation %.2g (to %.0e); electrical columns zero (Octave lqr on the full matrices: %s)', ...
        name, n, 2 * ns, err, tol, raw);
end
