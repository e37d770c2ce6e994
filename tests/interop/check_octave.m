% Interop check with GNU Octave + control. Arguments: a folder holding
% model.mat, modes.txt (omega_rad_s of the nonzero modes), bode_J_K.csv (input J, output K,
% 1-based) and sim.csv (piezolink simulate --linear with a torque pulse of 0.01 N m for 0.05 s).
% Prints one line per check; exits 1 on the first failure.
function check_octave(dir)
  pkg load control
  d = load(fullfile(dir, 'model.mat'));
  sys = ss(d.A, d.B, d.C, d.D);
  n = size(d.A, 1);
  % eig(A) against piezolink modes (nonzero ones), 1e-8 relative
  w_pl = load(fullfile(dir, 'modes.txt'));
  e = eig(sys);
  w_oc = sort(imag(e(imag(e) > 0.5 * min(w_pl))));
  m = min(numel(w_pl), numel(w_oc));
  if m < numel(w_pl) fail('eig: %d oscillatory eigenvalues, piezolink lists %d', numel(w_oc), numel(w_pl)); end
  rel = max(abs(w_oc(1:m) - w_pl(1:m)) ./ w_pl(1:m));
  check(rel <= 1e-8, 'eig(A) vs piezolink modes, %d modes: max relative difference %.3g', m, rel);
  % frequency response at 50 frequencies: C (jwI - A)^-1 B and freqresp(ss) vs piezolink bode
  files = dir_list(dir);
  for k = 1:numel(files)
    tok = regexp(files{k}, 'bode_(\d+)_(\d+)\.csv', 'tokens');
    in = str2double(tok{1}{1}); out = str2double(tok{1}{2});
    b = dlmread(fullfile(dir, files{k}), ',', 1, 0);
    f = b(:, 1); g = b(:, 4) + 1i * b(:, 5);
    g1 = zeros(size(f)); 
    for i = 1:numel(f)
      g1(i) = d.C(out, :) * ((1i * 2 * pi * f(i) * eye(n) - d.A) \ d.B(:, in));
    end
    H = freqresp(sys(out, in), 2 * pi * f);
    g2 = H(:);
    r1 = max(abs(g1 - g) ./ abs(g)); r2 = max(abs(g2 - g) ./ abs(g));
    check(numel(f) == 50 && r1 <= 1e-8 && r2 <= 1e-8, ...
          'frequency response %s -> %s at %d frequencies: C(jwI-A)^-1B %.3g, freqresp(ss) %.3g', ...
          d.input_names{in}, d.output_names{out}, numel(f), r1, r2);
  end
  % lsim of the pulse (zero-order hold, exact for the piecewise-constant input) vs simulate --linear
  s = dlmread(fullfile(dir, 'sim.csv'), ',', 1, 0);
  t = s(:, 1); dt = t(2) - t(1);
  u = zeros(numel(t), size(d.B, 2));
  u(t < 0.05 - dt / 2, 1) = 0.01;
  y = lsim(c2d(sys, dt, 'zoh'), u, t);
  for k = [1 2]   % theta (column 2 of sim.csv), tip (column 4)
    col = [2 4](k);
    err = max(abs(y(:, k) - s(:, col))) / max(abs(s(:, col)));
    check(err <= 1e-6, 'lsim(c2d(sys, dt, zoh)) vs simulate --linear, %s: max difference %.3g of the peak', ...
          d.output_names{k}, err);
  end
end

function files = dir_list(dir)
  l = dir_entries(dir);
  files = l(~cellfun(@isempty, regexp(l, '^bode_\d+_\d+\.csv$')));
end
function l = dir_entries(d)
  s = readdir(d); l = s(:)';
end
function check(ok, fmt, varargin)
  msg = sprintf(fmt, varargin{:});
  if ok
    printf('octave: ok: %s\n', msg);
  else
    fail(msg);
  end
end
function fail(fmt, varargin)
  printf('octave: FAILED: %s\n', sprintf(fmt, varargin{:}));
  exit(1);
end
