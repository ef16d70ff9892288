# Dumps Praat autocorrelation F0 (50-500 Hz, standard settings) at 10 ms for every WAV in a
# folder, as <name>.csv (time_s, f0_hz; 0 = unvoiced), for bench/f0_eval --external.
#   praat --run bench/praat_f0_dump.praat IN_DIR/ OUT_DIR/   (both with a trailing slash)
form Dump
  sentence in_dir ./
  sentence out_dir ./praat_out/
endform
list = Create Strings as file list: "list", in_dir$ + "*.wav"
n = Get number of strings
for k to n
  selectObject: list
  f$ = Get string: k
  name$ = f$ - ".wav"
  snd = Read from file: in_dir$ + f$
  dur = Get total duration
  pitch = To Pitch (ac): 0, 50, 15, "no", 0.03, 0.45, 0.01, 0.35, 0.14, 500
  nfr = ceiling(dur * 100)
  out$ = out_dir$ + name$ + ".csv"
  writeFileLine: out$, "time_s,f0_hz"
  for i from 0 to nfr - 1
    t = i / 100
    v = Get value at time: t, "Hertz", "linear"
    if v = undefined
      v = 0
    endif
    appendFileLine: out$, fixed$(t, 2), ",", fixed$(v, 3)
  endfor
  removeObject: snd, pitch
endfor
