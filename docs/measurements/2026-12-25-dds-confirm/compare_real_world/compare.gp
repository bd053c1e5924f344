# The compared learning curves from compare.dat: gnuplot compare.gp
if (!exists("out")) out = "compare.png"
set terminal pngcairo size 1200,800 font "sans,11"
set termoption noenhanced
set output out
set grid
set key bottom left
set xlabel "fine-tuning episodes"
set ylabel "evaluation success rate (95 % Wilson interval)"
set yrange [0:1.02]
set xrange [-30:1030]
plot "compare.dat" index 0 using ($1+-6):2:3:4 with yerrorlines lw 2 pt 7 title "Table_VI_alone_in_process_3_seeds", \
     "compare.dat" index 1 using ($1+-2):2:3:4 with yerrorlines lw 2 pt 7 title "Table_VI_alone_over_DDS_2026-12-24", \
     "compare.dat" index 2 using ($1+2):2:3:4 with yerrorlines lw 2 pt 7 title "shipped_in_process_3_seeds", \
     "compare.dat" index 3 using ($1+6):2:3:4 with yerrorlines lw 2 pt 7 title "shipped_over_DDS"
