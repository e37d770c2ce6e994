% Interop check of piezolink poles and zeros with GNU Octave + control (zero: the invariant zeros by SLICOT AB08ND). Argument: a folder with
% model.mat (piezolink export with named outputs), poles.csv (piezolink poles, every mode) and
% zeros_K.csv with zeros_K.txt ("INPUT OUTPUT", the channel). Prints one line per check; exits 1
% on the first failure.
function check_freq_cli(dir)
  pkg load control
  d = load(fullfile(dir, 'model.mat'));
  % the poles: eig(A) against piezolink poles, each matched to the nearest eigenvalue
  p = dlmread(fullfile(dir, 'poles.csv'), ',', 1, 0); % index,mode,kind(0),freq,omega,zeta,re,im
  s_pl = p(:, 7) + 1i * p(:, 8);
  e = eig(d.A);
  check(numel(e) == numel(s_pl), 'eig(A): %d eigenvalues, piezolink lists %d poles', numel(e), numel(s_pl));
  rel = match(s_pl, e, 1e-6 * max(abs(e)));
  check(rel <= 1e-7, 'eig(A) vs piezolink poles, %d poles: max difference %.3g of |s|', numel(s_pl), rel);
  k = 1;
  while exist(fullfile(dir, sprintf('zeros_%d.csv', k)), 'file')
    ch = strsplit(strtrim(fileread(fullfile(dir, sprintf('zeros_%d.txt', k)))), ' ');
    in = name_index(d.input_names, input_name(ch{1}));
    out = name_index(d.output_names, ch{2});
    z = dlmread(fullfile(dir, sprintf('zeros_%d.csv', k)), ',', 1, 0); % index,kind(0),freq,omega,zeta,re,im
    z_pl = z(:, 6) + 1i * z(:, 7);
    % the channel scaled to unit size (a charge's feedthrough C_K is 1e-14 F: unscaled, AB08ND
    % returns wrong zeros); scaling the input and the output leaves the zeros unchanged
    b = d.B(:, in); c = d.C(out, :); dd = d.D(out, in);
    sb = 1 / max(abs(b)); sc = 1 / max(abs([c dd]));
    z_oc = zero(ss(d.A, b * sb, c * sc, dd * sc * sb));
    % the low zeros (|s| up to the 8th smallest): QZ on the first-order form loses the high ones
    lim = sort(abs(z_pl))(min(8, numel(z_pl))) * 1.0001;
    low_pl = z_pl(abs(z_pl) <= lim);
    rel = match(low_pl, z_oc, 1e-9 * lim);
    n_oc = sum(abs(z_oc) <= lim * 0.999);
    n_pl = sum(abs(z_pl) <= lim * 0.999);
    check(rel <= 1e-5 && n_oc == n_pl, ...
          'zero %s -> %s: %d zeros below %.4g rad/s (Octave %d), max difference %.3g of |s|', ch{1}, ch{2}, ...
          n_pl, lim * 0.999, n_oc, rel);
    k = k + 1;
  end
end

% The largest distance from each a to the nearest b, relative to max(|a|, floor).
function rel = match(a, b, floor)
  rel = 0;
  for i = 1:numel(a)
    rel = max(rel, min(abs(b - a(i))) / max(abs(a(i)), floor));
  end
end

function n = input_name(s)
  if strcmp(s, 'torque') n = 'tau';
  elseif strcmp(s, 'tipforce') n = 'F_tip';
  else n = ['V' s(7:end)]; end
end

function i = name_index(names, n)
  i = find(strcmp(cellstr(names), n));
  if isempty(i) fail('no %s in the export (%s)', n, strjoin(cellstr(names), ', ')); end
  i = i(1);
end

function check(ok, varargin)
  msg = sprintf(varargin{:});
  if ok printf('ok   %s\n', msg); else fail('%s', msg); end
end

function fail(varargin)
  printf('FAILED: %s\n', sprintf(varargin{:}));
  exit(1);
end
