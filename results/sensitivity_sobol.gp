set terminal pngcairo size 900,500 font 'Sans,11'
set output 'sensitivity_sobol.png'
set termoption noenhanced
set grid y
set style fill solid 0.6
set boxwidth 0.35
set key outside top center horizontal
set yrange [-0.24842875570506945:1.1]
set ylabel 'Sobol index of ln J (share of its variance)'
set xlabel 'gain'
set title 'Sobol indices of ln J over the gain bounds (bars: bootstrap intervals)'
set xrange [-0.6:5.6]
plot 'sensitivity_sobol.dat' using ($1-0.18):3:xtic(2) with boxes title 'first order', \
     '' using ($1-0.18):3:4:5 with yerrorbars lc rgb 'black' pt 0 notitle, \
     '' using ($1+0.18):6 with boxes title 'total', \
     '' using ($1+0.18):6:7:8 with yerrorbars lc rgb 'black' pt 0 notitle
